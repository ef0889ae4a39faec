"""hbvs run: hardware in the loop with a simulated e-puck and an MJPEG camera."""

from __future__ import annotations

import json
import math

import pytest

from hbvs.cli import main
from hbvs.core.geometry import Pose
from hbvs.record.runlog import read_log
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.sim.stream import MjpegServer


@pytest.mark.slow
def test_run_homes_a_simulated_epuck_through_an_mjpeg_camera(tmp_path, capsys, world):
    """Hardware in the loop: the e-puck firmware on a pty moves a pose; a rendered MJPEG stream
    on localhost shows the view from it; hbvs run closes the loop in real time."""
    d, renderer = world
    start = Pose.from_degrees(0.12, -0.40, 20)
    with (
        SimulatedEpuck(start=start) as robot,
        MjpegServer(lambda: renderer.render(robot.pose), fps=25) as cam,
    ):
        code = main(
            [
                "run",
                "--camera",
                cam.url,
                "--robot",
                f"epuck:{robot.port}",
                "--protocol",
                "binary",
                "--target",
                str(d / "target.png"),
                "--calibration",
                str(d / "camera.yaml"),
                "--rate",
                "5",
                "--duration",
                "90",
                "--out",
                str(tmp_path / "run"),
                "--json",
            ]
        )
        final = robot.pose
        assert robot.speed == (0, 0)
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    assert summary["stop_reason"] == "converged"
    assert math.hypot(final.x, final.z) <= 0.01
    assert abs(math.degrees(final.phi)) <= 0.5
    assert len(read_log(tmp_path / "run" / "log.csv")["step"]) == summary["iterations"]
