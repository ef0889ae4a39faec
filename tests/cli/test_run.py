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


def test_a_stop_the_robot_does_not_confirm_is_a_fault_after_the_summary(
    tmp_path, capsys, world, monkeypatch
):
    """The run's own end (here the frames' end) is reported, then one line says the robot may
    still be moving, and the exit status is 1; the summary says how the stop went."""
    import cv2

    from hbvs.core.geometry import Pose
    from hbvs.robot.dryrun import DryRunDrive

    d, renderer = world
    frames = tmp_path / "frames"
    frames.mkdir()
    for k in range(3):
        cv2.imwrite(str(frames / f"f{k}.png"), renderer.render(Pose.from_degrees(0.12, -0.4, 20)))
    monkeypatch.setattr(DryRunDrive, "stop", lambda self: False)  # no answer to the stop
    argv = ["run", "--camera", str(frames), "--robot", "dry-run", "--target", str(d / "target.png")]
    argv += ["--calibration", str(d / "camera.yaml"), "--out", str(tmp_path / "run")]
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert "ended end of frames" in captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert "did not confirm the stop (not confirmed): it may still be moving" in lines[0]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["robot_stop"] == "not confirmed"


def test_a_camera_that_fails_mid_run_is_one_line_named_after_the_command(tmp_path, capsys, world):
    """A frame of another size than the calibration ends the run at once as camera lost: one
    line on the error stream, ``hbvs run: error: camera lost: ...``, exit 1, robot stopped."""
    import cv2
    import numpy as np

    d, _ = world
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "f0.png"), np.zeros((100, 100), np.uint8))
    argv = ["run", "--camera", str(frames), "--robot", "dry-run", "--target", str(d / "target.png")]
    argv += ["--calibration", str(d / "camera.yaml"), "--out", str(tmp_path / "run")]
    assert main(argv) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hbvs run: error: camera lost:"), lines
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["stop_reason"] == "camera lost"
