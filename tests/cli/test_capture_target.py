"""hbvs capture-target: refuses a view without texture."""

from __future__ import annotations

import cv2
import numpy as np

from hbvs.cli import main
from hbvs.core.geometry import Pose

from ..support import one_line_error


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


def test_a_still_image_is_its_own_target_without_skip_0(tmp_path, capsys, world):
    """A photo as the camera: one frame, then it ends; its frame is saved, and it says so."""
    _, renderer = world
    still = tmp_path / "photo.png"
    cv2.imwrite(str(still), renderer.render(Pose(0.0, 0.0, 0.0)))
    out = tmp_path / "target.png"
    assert main(["capture-target", "--camera", str(still), "--out", str(out)]) == 0
    assert "the source ended after 1 frame(s)" in capsys.readouterr().out
    assert np.array_equal(cv2.imread(str(out)), cv2.imread(str(still)))
    empty = tmp_path / "frames"
    empty.mkdir()
    assert main(["capture-target", "--camera", str(empty), "--out", str(tmp_path / "e.png")]) == 1
    capsys.readouterr()
    assert not (tmp_path / "e.png").exists()


def test_a_damaged_frame_in_a_folder_is_an_error_not_the_end_of_the_recording(
    tmp_path, capsys, world
):
    """Frames f1, a damaged f2, f3: nothing is saved (f1 is not the last frame, f3 is), and the
    advice is one capture-target can follow (it has no --skip-bad-frames)."""
    _, renderer = world
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "f1.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
    (frames / "f2.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8)
    cv2.imwrite(str(frames / "f3.png"), renderer.render(Pose(0.02, 0.0, 0.0)))
    out = tmp_path / "target.png"
    assert main(["capture-target", "--camera", str(frames), "--out", str(out)]) == 1
    said = one_line_error(capsys)
    assert "recorded frame f2.png is unreadable" in said
    assert said.endswith("fix the recording, or move that frame out of the folder")
    assert "--skip-bad-frames" not in said and not out.exists()
    (frames / "f2.png").unlink()
    assert main(["capture-target", "--camera", str(frames), "--out", str(out)]) == 0
    assert "the source ended after 2 frame(s)" in capsys.readouterr().out
    assert np.array_equal(cv2.imread(str(out)), cv2.imread(str(frames / "f3.png")))
