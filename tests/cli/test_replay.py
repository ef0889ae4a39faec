"""hbvs replay: a recorded simulation replayed exactly; end of frames; bad frames."""

from __future__ import annotations

import json

import pytest

from hbvs.cli import EXIT_NOT_REACHED, main
from hbvs.record.runlog import read_log


@pytest.mark.slow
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
    assert code == EXIT_NOT_REACHED  # the recording ends before the robot is home
    assert json.loads(capsys.readouterr().out)["stop_reason"] == "time limit"  # as recorded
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


@pytest.fixture
def recording(tmp_path):
    """Three recorded frames of the report's start, with the target and the calibration."""
    import cv2

    from hbvs.core.camera_files import save_camera
    from hbvs.core.geometry import Pose
    from hbvs.record.frames import FrameRecorder

    from ..scenes import CAMERA, image

    rec = FrameRecorder(tmp_path / "frames")
    for k in range(3):
        rec.write(0.1 * k, image("wall", Pose.from_degrees(0.12, -0.40, 20 - k)))
    rec.close()
    cv2.imwrite(str(tmp_path / "target.png"), image("wall", Pose(0.0, 0.0, 0.0)))
    save_camera(CAMERA, tmp_path / "camera.yaml")
    return tmp_path


def _replay(rec, out, *extra):
    return main(
        [
            "replay",
            str(rec / "frames"),
            "--target",
            str(rec / "target.png"),
            "--calibration",
            str(rec / "camera.yaml"),
            "--out",
            str(rec / out),
            "--json",
            *extra,
        ]
    )


@pytest.mark.slow
def test_replay_ends_with_end_of_frames_and_not_reached(recording, capsys):
    assert _replay(recording, "out") == EXIT_NOT_REACHED
    s = json.loads(capsys.readouterr().out)
    assert s["stop_reason"] == "end of frames" and s["frames"] == 3
    assert s["frames_skipped"] == []


@pytest.mark.slow
def test_replay_skips_and_counts_bad_frames_when_asked(recording, capsys):
    (recording / "frames" / "frame_000001.png").write_bytes(b"garbage")
    assert _replay(recording, "out", "--skip-bad-frames") == EXIT_NOT_REACHED
    s = json.loads(capsys.readouterr().out)
    assert s["frames_skipped"] == ["frame_000001.png"] and s["frames"] == 2
    saved = json.loads((recording / "out" / "summary.json").read_text())
    assert saved["frames_skipped"] == ["frame_000001.png"]


@pytest.mark.slow
def test_replay_stops_at_a_bad_frame_with_exit_1_by_default(recording, capsys):
    (recording / "frames" / "frame_000002.png").write_bytes(b"garbage")
    assert _replay(recording, "out") == 1
    captured = capsys.readouterr()
    line = captured.err.strip()
    assert "\n" not in line and "Traceback" not in line
    assert "frame_000002.png is unreadable" in line and "--skip-bad-frames" in line
    s = json.loads(captured.out)
    assert s["frames"] == 2 and "frame_000002.png" in s["message"]
    assert len(read_log(recording / "out" / "log.csv")["step"]) == 2
