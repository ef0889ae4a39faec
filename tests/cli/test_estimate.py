"""hbvs estimate: outputs and one-line errors."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from hbvs.cli import main
from hbvs.core.geometry import Pose

from ..scenes import CAMERA, image
from ..support import one_line_error


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    from hbvs.core.camera_files import save_camera

    d = tmp_path_factory.mktemp("pair")
    cv2.imwrite(str(d / "target.png"), image("wall", Pose(0.0, 0.0, 0.0)))
    cv2.imwrite(str(d / "current.png"), image("wall", Pose.from_degrees(0.12, -0.40, 20)))
    save_camera(CAMERA, d / "camera.yaml")
    return d


def _write(path, data: bytes):
    path.write_bytes(data)
    return path


def _png(path, img):
    cv2.imwrite(str(path), img)
    return path


def test_estimate_json_with_calibration(pair, capsys, tmp_path):
    draw = tmp_path / "m.png"
    code = main(
        [
            "estimate",
            str(pair / "target.png"),
            str(pair / "current.png"),
            "--calibration",
            str(pair / "camera.yaml"),
            "--json",
            "--draw",
            str(draw),
        ]
    )
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    H = np.array(doc["H_pixels"])
    assert H.shape == (3, 3) and H[2, 2] == pytest.approx(1.0)
    assert doc["inliers"] <= doc["matches"] and doc["inliers"] > 100
    assert doc["h13"] == pytest.approx(216.2, abs=1.0)  # closed form at 554.26 px
    assert doc["psi_deg"] == pytest.approx(16.70, abs=0.3)
    assert doc["pose_scaled"]["phi_deg"] == pytest.approx(20.0, abs=0.3)
    assert doc["pose_scaled"]["x_over_d"] == pytest.approx(0.24, abs=0.01)
    assert doc["reasons"] == {}
    img = cv2.imread(str(draw))
    assert img.shape == (480, 1280, 3)


def test_estimate_without_calibration_says_why_epipoles_are_missing(pair, capsys):
    assert main(["estimate", str(pair / "target.png"), str(pair / "current.png"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["h13"] is not None and doc["e_cx"] is None and doc["psi_deg"] is None
    assert "calibration" in doc["reasons"]["e_cx"]


def test_estimate_fundamental_on_a_wall_is_null_with_reason(pair, capsys):
    main(
        [
            "estimate",
            str(pair / "target.png"),
            str(pair / "current.png"),
            "--calibration",
            str(pair / "camera.yaml"),
            "--epipoles",
            "fundamental",
            "--json",
        ]
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["e_tx"] is None and "one plane" in doc["reasons"]["e_tx"]


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda d: d / "missing.png", "image not found"),
        (lambda d: _write(d / "notimage.png", b"hello"), "not an image"),
        (lambda d: _png(d / "blank.png", np.full((480, 640), 128, np.uint8)), "too little texture"),
        (
            lambda d: _png(
                d / "noise.png",
                np.random.default_rng(0).integers(0, 255, (480, 640), dtype=np.uint8),
            ),
            "too few",
        ),
        (
            lambda d: _png(d / "small.png", image("wall", Pose(0.0, 0.0, 0.0))[:240, :320]),
            "calibration is for 640x480",
        ),
    ],
)
def test_estimate_bad_current_images(pair, capsys, tmp_path, make, match):
    current = make(tmp_path)
    code = main(
        [
            "estimate",
            str(pair / "target.png"),
            str(current),
            "--calibration",
            str(pair / "camera.yaml"),
        ]
    )
    assert code == 1
    assert match in one_line_error(capsys)


def test_estimate_bad_calibration_file(pair, capsys, tmp_path):
    bad = tmp_path / "cal.yaml"
    bad.write_text("image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [1, 2, 3]\n")
    code = main(
        ["estimate", str(pair / "target.png"), str(pair / "current.png"), "--calibration", str(bad)]
    )
    assert code == 1
    assert "3x3" in one_line_error(capsys)


def test_a_drawing_over_a_link_replaces_the_link_not_its_target(pair, capsys, tmp_path):
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"the user's own file")
    draw = tmp_path / "m.png"
    draw.symlink_to(mine)
    argv = ["estimate", str(pair / "target.png"), str(pair / "current.png"), "--draw", str(draw)]
    assert main([*argv, "--overwrite"]) == 0
    capsys.readouterr()
    assert mine.read_bytes() == b"the user's own file" and not draw.is_symlink()
    assert cv2.imread(str(draw)).shape == (480, 1280, 3)
