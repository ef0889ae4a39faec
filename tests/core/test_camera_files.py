"""Calibration files: OpenCV YAML/JSON and ROS camera_info, and their errors."""

from __future__ import annotations

import os

import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.camera_files import load_camera, save_camera
from hbvs.core.errors import InputError
from hbvs.core.geometry import intrinsic_matrix

CAM = Camera(
    640,
    480,
    intrinsic_matrix(535.9, 536.1, 342.3, 235.6),
    np.array([-0.27, -0.04, 0.002, -0.0003, 0.24]),
)


@pytest.mark.parametrize(
    ("name", "fmt"), [("c.yaml", "opencv"), ("c.json", "opencv"), ("c.yml", "ros")]
)
def test_round_trip(tmp_path, name, fmt):
    path = save_camera(CAM, tmp_path / name, fmt)
    back = load_camera(path)
    np.testing.assert_allclose(back.K, CAM.K)
    np.testing.assert_allclose(back.dist, CAM.dist)
    assert (back.width, back.height) == (640, 480)


def test_reads_opencvs_sample_calibration(real_data):
    cam = load_camera(real_data / "chessboard_left" / "left_intrinsics.yml")
    assert cam.K[0, 0] == pytest.approx(535.9157, abs=1e-3)
    assert cam.dist.size == 5 and (cam.width, cam.height) == (640, 480)


def test_reads_a_ros_camera_info_file(tmp_path):
    f = tmp_path / "epuck.yaml"
    f.write_text(
        "image_width: 640\nimage_height: 480\ncamera_name: epuck\n"
        "camera_matrix:\n  rows: 3\n  cols: 3\n"
        "  data: [940.8, 0, 320.1, 0, 942.7, 223.6, 0, 0, 1]\n"
        "distortion_model: plumb_bob\n"
        "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.1, -0.2, 0, 0, 0]\n"
    )
    cam = load_camera(f)
    assert cam.K[1, 1] == pytest.approx(942.7) and cam.dist[1] == pytest.approx(-0.2)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [1, 2, 3, 4]\n", "3x3"),
        (
            "image_width: 640\ncamera_matrix:\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n",
            "ROS camera_info",
        ),
        ("just some text\n", "not a camera calibration"),
        ("a: [1, 2\n", "not valid YAML"),
        ("%YAML:1.0\n---\nfoo: 1\n", "no camera_matrix"),
        (
            "image_width: 640\nimage_height: 480\ncamera_matrix:\n"
            "  data: [500, 0, 320, 0, 500, 240, 0, 0, 2]\n",
            "camera matrix must be",
        ),
    ],
)
def test_bad_files_are_input_errors(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        load_camera(f)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_camera(tmp_path / "none.yaml")


def test_undistort_inverts_distort():
    pts = np.array([[10.0, 20.0], [320.0, 240.0], [600.0, 450.0]])
    np.testing.assert_allclose(CAM.undistort_points(CAM.distort_points(pts)), pts, atol=1e-3)


def test_with_size_scales_the_intrinsics():
    half = CAM.with_size(320, 240)
    assert half.K[0, 0] == pytest.approx(CAM.K[0, 0] / 2)
    assert half.K[0, 2] == pytest.approx((CAM.K[0, 2] + 0.5) / 2 - 0.5)


ROS_K = "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: {}\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (ROS_K.format("['a', 0, 320, 0, 500, 240, 0, 0, 1]"), "numbers only"),
        (ROS_K.format("[[500, 0, 320], [0, 500, 240], [0, 0]]"), "numbers only"),
        (ROS_K.format("[500, 0, 320, 0, 500, 240, 0, 0]"), "says 3x3 but holds 8"),
        (ROS_K.format("[true, 0, 320, 0, 500, 240, 0, 0, 1]"), "numbers only"),
        (ROS_K.format("[.inf, 0, 320, 0, 500, 240, 0, 0, 1]"), "finite"),
        (ROS_K.format("[500, 0, 320, 0, 500, 240, 0, 0, 1]").replace("640", ".inf"), "image_width"),
        (ROS_K.format("[500, 0, 320, 0, 500, 240, 0, 0, 1]").replace("640", "6.5"), "image_width"),
        (
            ROS_K.format("[500, 0, 320, 0, 500, 240, 0, 0, 1]") + "distortion_coefficients:\n"
            "  data: [x, 0, 0, 0, 0]\n",
            "distortion_coefficients.data",
        ),
        ("a: &x [1, 2]\nb: *x\n", "aliases"),
        (
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
            "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320. ]\n",
            "malformed OpenCV",
        ),
    ],
)
def test_malformed_files_are_one_line_input_errors(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(InputError, match=match) as info:
        load_camera(f)
    assert "\n" not in str(info.value)


def test_a_yaml_alias_bomb_is_refused_before_it_expands(tmp_path):
    lines = ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        lines.append(f"{name}: &{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    f = tmp_path / "bomb.yaml"
    f.write_text("\n".join(lines) + "\n")
    assert f.stat().st_size < 700  # 9**9 strings once expanded
    with pytest.raises(InputError, match="aliases"):
        load_camera(f)


def test_huge_files_and_pipes_are_refused(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * 300_000)
    with pytest.raises(InputError, match="larger than"):
        load_camera(big)
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        load_camera(fifo)


def test_a_failed_save_keeps_the_old_file(tmp_path):
    path = save_camera(CAM, tmp_path / "c.yaml")
    before = path.read_bytes()
    with pytest.raises(InputError, match=r"\.yaml, \.yml or \.json"):
        save_camera(CAM, tmp_path / "c.txt")
    with pytest.raises(InputError, match="cannot write"):
        save_camera(CAM, tmp_path / "missing" / "c.yaml")
    (tmp_path / "d.yaml").mkdir()
    with pytest.raises(InputError, match="cannot write"):
        save_camera(CAM, tmp_path / "d.yaml", "ros")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml", "d.yaml"]  # no temporaries
