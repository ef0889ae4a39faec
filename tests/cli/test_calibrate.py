"""hbvs calibrate: a loadable calibration, one-line errors."""

from __future__ import annotations

import json

import cv2
import pytest

from hbvs.cli import main

from ..support import one_line_error


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


def _png(path, img):
    cv2.imwrite(str(path), img)
    return path


def test_calibrate_writes_a_loadable_file(real_data, capsys, tmp_path):
    from hbvs.core.camera_files import load_camera

    views = [str(p) for p in sorted((real_data / "chessboard_left").glob("left*.jpg"))]
    out = tmp_path / "cam.yaml"
    assert (
        main(
            [
                "calibrate",
                *views,
                "--board",
                "9x6",
                "--square",
                "0.025",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["rms_px"] <= 0.5 and doc["board_not_found"] == [] and len(doc["per_view_px"]) == 13
    assert load_camera(out).K[0, 0] == pytest.approx(doc["fx"])


@pytest.mark.parametrize(("board", "match"), [("9by6", "COLSxROWS"), ("1x6", "COLSxROWS")])
def test_calibrate_bad_board(capsys, tmp_path, board, match):
    with pytest.raises(SystemExit):
        main(
            [
                "calibrate",
                "x.png",
                "--board",
                board,
                "--square",
                "0.025",
                "--out",
                str(tmp_path / "c.yaml"),
            ]
        )
    assert match in one_line_error(capsys)


def test_calibrate_wrong_board_size_names_the_views(real_data, capsys, tmp_path):
    views = [str(p) for p in sorted((real_data / "chessboard_left").glob("left*.jpg"))[:3]]
    code = main(
        [
            "calibrate",
            *views,
            "--board",
            "7x7",
            "--square",
            "0.025",
            "--out",
            str(tmp_path / "c.yaml"),
        ]
    )
    assert code == 1
    assert "found in 0 of 3" in one_line_error(capsys)


def test_calibrate_reports_coverage_and_repeats(real_data, capsys, tmp_path):
    views = [str(p) for p in sorted((real_data / "chessboard_left").glob("left*.jpg"))[:4]]
    out = tmp_path / "cam.yaml"
    args = ["calibrate", *views, views[0], "--board", "9x6", "--square", "0.025", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["duplicates"] == [{"view": views[0], "repeats": views[0]}]
    assert 0.1 < doc["coverage"] < 1 and len(doc["per_view_px"]) == 4
    assert main([*args, "--out", str(tmp_path / "again.yaml")]) == 0
    text = capsys.readouterr().out
    assert "repeats dropped 1" in text and f"repeats {views[0]}: {views[0]}" in text
    assert f"the boards covered {doc['coverage']:.0%} of the image" in text


def test_calibrate_refuses_to_write_over_a_view_before_any_work(real_data, capsys, tmp_path):
    views = sorted((real_data / "chessboard_left").glob("left*.jpg"))[:3]
    link = tmp_path / "view.yaml"  # a view under a calibration's name (a hard link)
    link.hardlink_to(views[2])
    before = link.read_bytes()
    args = [str(views[0]), str(views[1]), str(link), "--board", "9x6", "--square", "0.025"]
    assert main(["calibrate", *args, "--out", str(link)]) == 1
    assert "is an input" in one_line_error(capsys)
    assert link.read_bytes() == before
