"""Calibration on OpenCV's sample chessboard views (tests/data/chessboard_left)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hbvs.core.errors import EstimationError, InputError
from hbvs.vision.calibrate import board_coverage, board_points, calibrate, corner_distance


@pytest.fixture
def reference(real_data):
    """OpenCV's reference calibration of the views (absent data: skipped, but never on CI)."""
    path = real_data / "chessboard_left" / "left_intrinsics.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    fs.release()
    return K


def test_calibration_matches_opencvs_reference(real_data, reference):
    views = sorted((real_data / "chessboard_left").glob("left*.jpg"))
    res = calibrate(views, (9, 6), 0.025)
    K = res.camera.K
    assert K[0, 0] == pytest.approx(reference[0, 0], rel=0.01)
    assert K[1, 1] == pytest.approx(reference[1, 1], rel=0.01)
    assert abs(K[0, 2] - reference[0, 2]) <= 3 and abs(K[1, 2] - reference[1, 2]) <= 3
    assert res.rms_px <= 0.5
    assert len(res.per_view_px) == 13 and res.not_found == []
    assert (res.camera.width, res.camera.height) == (640, 480)


def test_views_without_the_board_are_named(real_data, tmp_path):
    views = sorted((real_data / "chessboard_left").glob("left*.jpg"))[:4]
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 200, np.uint8))
    res = calibrate([*views, blank], (9, 6), 0.025)
    assert res.not_found == [str(blank)]


def test_too_few_views_and_mixed_sizes(real_data, tmp_path):
    views = sorted((real_data / "chessboard_left").glob("left*.jpg"))
    with pytest.raises(EstimationError, match="found in 2 of 2"):
        calibrate(views[:2], (9, 6), 0.025)
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((240, 320), np.uint8))
    with pytest.raises(InputError, match="320x240, the first view 640x480: a calibration holds"):
        calibrate([views[0], small], (9, 6), 0.025)


def test_board_points_layout():
    pts = board_points((3, 2), 0.5)
    assert pts.shape == (6, 3)
    np.testing.assert_allclose(pts[:4], [[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [0, 0.5, 0]])


def test_repeated_views_are_dropped_and_counted(real_data, tmp_path):
    views = sorted((real_data / "chessboard_left").glob("left*.jpg"))[:4]
    copy = tmp_path / "copy.png"  # the same view re-encoded: corners within a fraction of a pixel
    cv2.imwrite(str(copy), cv2.imread(str(views[1])))
    res = calibrate([*views, views[0], copy], (9, 6), 0.025)
    assert res.duplicates == [(str(views[0]), str(views[0])), (str(copy), str(views[1]))]
    assert len(res.per_view_px) == 4


def test_the_same_view_three_times_is_not_a_calibration(real_data):
    view = sorted((real_data / "chessboard_left").glob("left*.jpg"))[0]
    with pytest.raises(EstimationError, match="only 1 of them distinct"):
        calibrate([view] * 3, (9, 6), 0.025)


def test_coverage_grows_with_views_from_elsewhere(real_data):
    views = sorted((real_data / "chessboard_left").glob("left*.jpg"))
    few = calibrate(views[:3], (9, 6), 0.025).coverage
    many = calibrate(views, (9, 6), 0.025).coverage
    assert 0.05 < few < many < 1.0


def test_board_coverage_of_known_outlines():
    square = np.array([[0, 0], [99, 0], [99, 99], [0, 99]], float)
    assert board_coverage([square], (200, 100)) == pytest.approx(0.5, abs=0.02)
    shifted = square + np.array([100.0, 0.0])
    assert board_coverage([square, shifted], (200, 100)) == pytest.approx(1.0, abs=0.02)
    assert corner_distance(square, square[::-1] + 0.5) == pytest.approx(0.5 * np.sqrt(2))
