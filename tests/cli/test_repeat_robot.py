"""hbvs repeat on hardware in the loop: a route taught in simulation, repeated in real time by
a simulated e-puck (its firmware on a pty, the ASCII protocol) through an MJPEG camera that
shows the arena from the robot's pose; the robot ends stopped at the last key. The binary
protocol repeats a route in real time in ``test_teach_robot.py`` (a route driven by hand with
a turn); its bytes are in ``tests/robot/test_epuck.py``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.core.geometry import Pose
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.route.folder import read_route
from hbvs.route.geometry import relative_pose
from hbvs.sim.arena import arena_scene
from hbvs.sim.build import build_camera
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.stream import MjpegServer

from ..support import one_line_error


@pytest.fixture(scope="module")
def route_l(tmp_path_factory):
    folder = tmp_path_factory.mktemp("taught") / "route"
    assert main(["teach", "--shape", "l", "--no-figures", "--out", str(folder)]) == 0
    return folder


@pytest.mark.slow
def test_a_simulated_epuck_repeats_an_l_route_and_ends_stopped(route_l, tmp_path, capsys):
    route = read_route(route_l)
    config = resolve_config()
    renderer = Renderer(
        arena_scene(config.route.arena),
        build_camera(config),
        SensorEffects(noise_std=2.0),
        np.random.default_rng(1),
    )
    start = Pose(*route.path_truth[0])
    with (
        SimulatedEpuck(start=start) as robot,
        MjpegServer(lambda: renderer.render(robot.pose), fps=25) as cam,
    ):
        code = main(
            [
                "repeat",
                str(route_l),
                "--robot",
                f"epuck:{robot.port}",
                "--protocol",
                "ascii",
                "--camera",
                cam.url,
                "--rate",
                "5",
                "--out",
                str(tmp_path / "run"),
                "--json",
            ]
        )
        final = robot.pose
        assert robot.speed == (0, 0)
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    # a late frame on a loaded machine may cost one search for the route, not more
    assert summary["stop_reason"] == "converged" and summary["relocalisations"] <= 1
    last = route.keys[-1].truth
    error = relative_pose(last, final)
    assert math.hypot(error.x, error.z) < 0.01 and abs(math.degrees(error.phi)) < 0.5


def test_on_a_robot_a_camera_is_required_and_a_route_of_points_refused(tmp_path, capsys):
    points = tmp_path / "points"
    args = ["teach", "--shape", "straight", "--fidelity", "points", "--no-figures"]
    assert main([*args, "--out", str(points)]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as exited:
        main(["repeat", str(points), "--robot", "dry-run"])
    assert exited.value.code == 2 and "--camera" in capsys.readouterr().err
    assert main(["repeat", str(points), "--robot", "dry-run", "--camera", "0"]) == 1
    assert "no key images" in one_line_error(capsys)
    with pytest.raises(SystemExit) as exited:
        main(["repeat", str(points), "--camera", "0"])
    assert exited.value.code == 2 and "--robot" in capsys.readouterr().err
