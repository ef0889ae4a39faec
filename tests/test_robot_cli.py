"""hbvs drive, capture-target, run (hardware in the loop), replay, and the library API."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from hbvs.camera import save_camera
from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.geometry import Pose
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.runlog import read_log
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.stream import MjpegServer

from .support import one_line_error


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A rendered scene, its target image and calibration on disk."""
    d = tmp_path_factory.mktemp("world")
    cfg = resolve_config()
    camera = build_camera(cfg)
    renderer = Renderer(
        build_scene(cfg).scene, camera, SensorEffects(noise_std=2.0), np.random.default_rng(0)
    )
    cv2.imwrite(str(d / "target.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
    save_camera(camera, d / "camera.yaml")
    return d, renderer


def test_drive_moves_then_stops(capsys):
    with SimulatedEpuck() as robot:
        code = main(["drive", "--robot", f"epuck:{robot.port}", "--v", "0.05", "--seconds", "0.3"])
        assert code == 0
        assert robot.received[0] == b"D,388,388\r" and robot.received[-1] == b"S\r"
        assert 0.005 < robot.pose.z < 0.03
    assert "stopped" in capsys.readouterr().out


def test_drive_to_a_missing_port(capsys, tmp_path):
    assert main(["drive", "--robot", f"epuck:{tmp_path / 'none'}", "--v", "0.1"]) == 1
    assert "cannot open the e-puck's serial port" in one_line_error(capsys)


def test_capture_target_refuses_a_blank_view(tmp_path, capsys, world):
    _, renderer = world
    blank, good = tmp_path / "blank", tmp_path / "good"
    blank.mkdir()
    good.mkdir()
    for k in range(3):
        cv2.imwrite(str(blank / f"f{k}.png"), np.full((480, 640), 120, np.uint8))
        cv2.imwrite(str(good / f"f{k}.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
    assert (
        main(
            [
                "capture-target",
                "--camera",
                str(blank),
                "--out",
                str(tmp_path / "t.png"),
                "--skip",
                "1",
            ]
        )
        == 1
    )
    assert "refusing this target" in one_line_error(capsys)
    assert (
        main(
            [
                "capture-target",
                "--camera",
                str(good),
                "--out",
                str(tmp_path / "t.png"),
                "--skip",
                "1",
            ]
        )
        == 0
    )
    assert cv2.imread(str(tmp_path / "t.png")).shape == (480, 640, 3)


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


def test_replay_reproduces_a_recorded_simulation(tmp_path, capsys):
    rec, run = tmp_path / "rec", tmp_path / "sim"
    assert (
        main(
            [
                "simulate",
                "--duration",
                "1.5",
                "--record",
                str(rec),
                "--out",
                str(run),
                "--no-figures",
            ]
        )
        == 3
    )
    capsys.readouterr()
    code = main(
        [
            "replay",
            str(rec / "frames"),
            "--target",
            str(rec / "target.png"),
            "--calibration",
            str(rec / "camera.yaml"),
            "--config",
            str(run / "config.toml"),
            "--out",
            str(tmp_path / "replay"),
            "--json",
        ]
    )
    assert code == 0
    a, b = read_log(run / "log.csv"), read_log(tmp_path / "replay" / "log.csv")
    assert len(a["step"]) == len(b["step"]) == 16
    for key in (
        "H_13",
        "H_33",
        "e_cx",
        "e_tx",
        "psi_deg",
        "x_over_d",
        "z_over_d",
        "inliers",
        "v_cmd",
        "w_cmd",
    ):
        assert a[key] == b[key], key


def test_library_api_example(world):
    from hbvs import HomingController, Status

    d, renderer = world
    ctl = HomingController(d / "target.png", d / "camera.yaml")
    cmd = ctl.update(renderer.render(Pose.from_degrees(0.12, -0.40, 20)), 0.0)
    assert cmd.status is Status.RUNNING and cmd.v > 0
    assert ctl.measurement.valid
    blank = ctl.update(np.zeros((480, 640), np.uint8), 0.1)
    assert blank.status is Status.HOLD and "texture" in blank.message
