"""The guarded rectify-and-track refinement against ground truth and against plain OpenCV.

Pairs with exact ground truth are made from the real photos in ``tests/data``: the Oxford
graffiti pairs (their own homographies), photos warped by a known zoom and in-plane rotation
(supersampled four times and area-averaged, so that a minified view is not aliased), and photos
put on the simulator's wall and rendered from a closer, turned camera. On each pair the default
estimator and plain OpenCV (SIFT with 2000 features, Lowe's ratio 0.8, ``cv2.findHomography``
with ``USAC_MAGSAC``) run on the same images; both are timed (recorded with
``record_property``, never asserted on) and their mean corner errors compared: where OpenCV
finds at least 50 inliers and is within 5 px, ours may be at most 5% or 0.05 px above it,
whichever is more (issue 22). Pairs that model a zoom lens's optics (``optics.py``: blur that
grows with the zoom, exposure, vignetting, sensor noise, JPEG, a little distortion) are held to
the same bound.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cache

import cv2
import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, homography_from_pose, transfer_distance
from hbvs.core.imageio import read_image, to_grey
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.scene import Scene, load_texture, wall_plane
from hbvs.sim.world import Wall
from hbvs.vision.estimator import Estimator, EstimatorParams, keypoint_positions
from hbvs.vision.features import FeatureParams, detect
from hbvs.vision.guard import HOLD_OUT_EVERY, Refinement
from hbvs.vision.refine import WINDOW_MARGIN_PX, TargetCorners, converging, trackable

from ..support import DATA
from .optics import similarity, zoom_lens_pair

#: Ours may be this much above OpenCV's mean corner error, or this many pixels (issue 22) ...
TOLERANCE = 1.05
MARGIN_PX = 0.05
#: ... on every pair where OpenCV finds at least this many inliers and is within this error.
MIN_OPENCV_INLIERS = 50
MAX_OPENCV_PX = 5.0

PHOTOS = {
    "graffiti": DATA / "oxford_graffiti" / "img1.png",
    "graffiti3": DATA / "oxford_graffiti" / "img3.png",
    "chessboard": DATA / "chessboard_left" / "left01.jpg",
}


@cache
def photo(name: str) -> np.ndarray:
    return read_image(PHOTOS[name], grey=True)


def view(src: np.ndarray, A: np.ndarray, size: tuple[int, int], k: int = 4) -> np.ndarray:
    """``src`` seen through ``A`` (pixel-centre convention), supersampled k x k, area-averaged."""
    w, h = size
    # output pixel i covers supersampled pixels k i .. k i + k - 1, centred on k i + (k - 1) / 2
    S = np.array([[k, 0, (k - 1) / 2], [0, k, (k - 1) / 2], [0, 0, 1.0]])
    big = cv2.warpPerspective(
        src, S @ A, (k * w, k * h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
    )
    return cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)


def noisy(img: np.ndarray, rng: np.random.Generator, std: float = 2.0) -> np.ndarray:
    return np.clip(np.round(img + rng.normal(0.0, std, img.shape)), 0, 255).astype(np.uint8)


def warped_pair(name: str, size: tuple[int, int], zoom: float, rot_deg: float):
    """Target and current views of a photo, the current zoomed and turned in the image plane."""
    src = photo(name)
    h0, w0 = src.shape
    centre_src = ((w0 - 1) / 2, (h0 - 1) / 2)
    centre_dst = ((size[0] - 1) / 2, (size[1] - 1) / 2)
    # the target just fills the frame with the photo; the current zooms in on it
    scale = 1.05 * max(size[0] / w0, size[1] / h0)
    A_target = similarity(scale, 0.0, centre_src, centre_dst)
    A_current = similarity(scale * zoom, rot_deg, centre_src, centre_dst)
    rng = np.random.default_rng(round(100 * zoom + rot_deg))
    target = noisy(view(src, A_target, size), rng)
    current = noisy(view(src, A_current, size), rng)
    return target, current, A_current @ np.linalg.inv(A_target)


def rendered_pair(name: str, zoom: float, yaw_deg: float, size=(320, 240), d: float = 0.5):
    """The photo on the simulator's wall, from the target and from a closer, turned camera."""
    camera = Camera.from_fov(*size, 60.0)
    # 0.7 m wide: the texture has about as many pixels per metre as the target view
    plane = wall_plane(Wall(d, width_m=0.7), load_texture(PHOTOS[name]))
    seed = round(100 * zoom + yaw_deg)
    renderer = Renderer(
        Scene((plane,)), camera, SensorEffects(noise_std=2.0), np.random.default_rng(seed)
    )
    pose = Pose.from_degrees(0.0, d - d / zoom, yaw_deg)  # the wall looks zoom times larger
    H = homography_from_pose(pose, camera.K, d)
    return renderer.render(Pose(0.0, 0.0, 0.0)), renderer.render(pose), H / H[2, 2]


def plain_opencv(target: np.ndarray, current: np.ndarray) -> tuple[np.ndarray | None, int]:
    """The reference: SIFT (2000), ratio test 0.8, ``cv2.findHomography`` with USAC_MAGSAC."""
    sift = cv2.SIFT_create(nfeatures=2000)
    kt, dt = sift.detectAndCompute(to_grey(target), None)
    kc, dc = sift.detectAndCompute(to_grey(current), None)
    if dt is None or dc is None or len(kt) < 2 or len(kc) < 2:
        return None, 0
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(dt, dc, k=2)
    good = [p[0] for p in knn if len(p) == 2 and p[0].distance < 0.8 * p[1].distance]
    if len(good) < 4:
        return None, 0
    src = np.float32([kt[m.queryIdx].pt for m in good])
    dst = np.float32([kc[m.trainIdx].pt for m in good])
    H, mask = cv2.findHomography(src, dst, cv2.USAC_MAGSAC, 3.0)
    return H, int(mask.sum()) if mask is not None else 0


@dataclass
class Comparison:
    label: str
    ours_px: float
    opencv_px: float
    opencv_inliers: int
    ours_s: float
    opencv_s: float
    accepted: bool  # whether any rectify-and-track pass was kept

    @property
    def counts(self) -> bool:
        return self.opencv_inliers >= MIN_OPENCV_INLIERS and self.opencv_px <= MAX_OPENCV_PX

    @property
    def beats(self) -> bool:
        """Within the bound of OpenCV's error, however far OpenCV is."""
        return self.ours_px <= max(TOLERANCE * self.opencv_px, self.opencv_px + MARGIN_PX)

    @property
    def ok(self) -> bool:
        return not self.counts or self.beats

    def __str__(self) -> str:
        return (
            f"{self.label}: ours {self.ours_px:.3f} px ({1000 * self.ours_s:.0f} ms, refinement "
            f"{'kept' if self.accepted else 'never kept'}), OpenCV {self.opencv_px:.3f} px "
            f"({self.opencv_inliers} inliers, {1000 * self.opencv_s:.0f} ms)"
        )


def compare(label: str, target: np.ndarray, current: np.ndarray, H_true: np.ndarray) -> Comparison:
    """Both pipelines on one pair, timed, with their mean corner errors against the truth."""
    h, w = target.shape[:2]
    camera = Camera.from_fov(w, h, 60.0)  # no distortion: the pixel homography is compared
    corners = camera.corners()
    t0 = time.perf_counter()
    H_cv, inliers = plain_opencv(target, current)
    t1 = time.perf_counter()
    est = Estimator(target, camera, EstimatorParams()).estimate(current)
    t2 = time.perf_counter()
    cv_px = transfer_distance(H_cv, H_true, corners) if H_cv is not None else math.inf
    ours_px = (
        transfer_distance(est.H_pixels, H_true, corners) if est.H_pixels is not None else math.inf
    )
    accepted = any(r.accepted for r in est.refinements)  # a later pass may find nothing more
    return Comparison(label, ours_px, cv_px, inliers, t2 - t1, t1 - t0, accepted)


def record(record_property, results: list[Comparison]) -> None:
    """Keep each pair's numbers in the report (``pytest -rA`` prints them; the XML holds them)."""
    for r in results:
        record_property(r.label, str(r))
        print(r)


# ---- the fast part: graffiti, and the zoom-and-turn pairs that the old refinement lost ----


@pytest.mark.parametrize(("k", "limit_px"), [(2, 0.35), (3, 0.6)])  # issue 14's bounds
def test_graffiti_against_ground_truth_and_opencv(record_property, k, limit_px):
    folder = DATA / "oxford_graffiti"
    r = compare(
        f"graffiti 1->{k}",
        read_image(folder / "img1.png"),
        read_image(folder / f"img{k}.png"),
        np.loadtxt(folder / f"H1to{k}p"),
    )
    record(record_property, [r])
    assert r.counts and r.ok, r
    assert r.accepted and r.ours_px <= limit_px, r


@pytest.mark.parametrize(
    ("name", "size", "zoom", "rot_deg"),
    [
        ("graffiti3", (320, 240), 2.0, 20),  # before issue 14: 1.03 px, OpenCV 0.73 px
        ("graffiti", (320, 240), 2.5, 15),  # before: 2.26 px, nearly twice its robust fit
        ("chessboard", (320, 240), 2.0, 0),  # before: 0.66 px, nearly twice its robust fit
        ("chessboard", (640, 480), 1.5, 20),
    ],
    ids=str,
)
def test_zoomed_and_turned_photo_beats_opencv(record_property, name, size, zoom, rot_deg):
    r = compare(
        f"{name} {size[0]}x{size[1]} zoom {zoom} turn {rot_deg}",
        *warped_pair(name, size, zoom, rot_deg),
    )
    record(record_property, [r])
    assert r.opencv_inliers >= MIN_OPENCV_INLIERS and r.beats and r.accepted, r


def test_rendered_approach_beats_opencv(record_property):
    # before issue 14 the estimator lost to OpenCV here (1.83 px against 1.26 px); since issue 22
    # the refinement's gain here is within the tracks' noise and is not kept (kept, it gave 0.84
    # px against the robust fit's 0.69)
    r = compare("rendered graffiti zoom 2.5 yaw 0", *rendered_pair("graffiti", 2.5, 0.0))
    record(record_property, [r])
    assert r.counts and r.ok, r


# ---- pairs that model a zoom lens (issue 22): never worse than plain OpenCV ----

#: (photo, zoom, turn, direction): the pairs on which the refinement of issue 14 lost, with
#: (then) OpenCV's and the returned corner errors
OPTICS_LOST = [
    ("graffiti", 1.3, 0, "in"),  # OpenCV 0.29 px, returned 0.66
    ("graffiti3", 1.8, 0, "in"),  # 0.29, 2.08
    ("graffiti3", 2.5, 0, "out"),  # 0.32, 0.59
    ("graffiti3", 2.5, 0, "in"),  # 3.49, 3.87
]


def optics_comparison(name: str, zoom: float, turn: float, direction: str, size=(320, 240)):
    label = f"optics {name} {size[0]}x{size[1]} zoom {zoom} turn {turn} {direction}"
    return compare(label, *zoom_lens_pair(photo(name), name, zoom, turn, direction, size))


@pytest.mark.parametrize(("name", "zoom", "turn", "direction"), OPTICS_LOST, ids=str)
def test_a_zoom_lens_pair_is_never_worse_than_opencv(record_property, name, zoom, turn, direction):
    r = optics_comparison(name, zoom, turn, direction)
    record(record_property, [r])
    assert r.counts and r.ok, r


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PHOTOS))
def test_grid_of_zoom_lens_pairs(record_property, name):
    results = [
        optics_comparison(name, zoom, turn, direction)
        for zoom in (1.3, 1.8, 2.5)
        for turn in (0, 20)
        for direction in ("in", "out")
    ]
    record(record_property, results)
    assert sum(r.counts for r in results) >= 8
    assert all(r.ok for r in results), "\n".join(map(str, results))


# ---- the wider grid (slow) ----


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PHOTOS))
@pytest.mark.parametrize("size", [(320, 240), (640, 480)], ids=["320x240", "640x480"])
def test_grid_of_zooms_and_turns(record_property, name, size):
    results = [
        compare(
            f"{name} {size[0]}x{size[1]} zoom {zoom} turn {rot}",
            *warped_pair(name, size, zoom, rot),
        )
        for zoom in (1.2, 1.5, 2.0, 2.5)
        for rot in (0, 10, 20, 30)
    ]
    record(record_property, results)
    assert sum(r.counts for r in results) >= 8  # the comparison is not vacuous
    assert all(r.ok for r in results), "\n".join(map(str, results))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PHOTOS))
def test_grid_of_rendered_approaches(record_property, name):
    results = [
        compare(f"rendered {name} zoom {zoom} yaw {yaw}", *rendered_pair(name, zoom, yaw))
        for zoom in (1.2, 1.5, 2.0, 2.5)
        for yaw in (0, 10, 20)
    ]
    record(record_property, results)
    assert sum(r.counts for r in results) >= 6
    assert all(r.ok for r in results), "\n".join(map(str, results))


# ---- the causes, one by one ----


def test_sift_keypoint_offset_is_removed():
    # a half turn is an exact pixel permutation: x -> (w - 1) - x, no interpolation; a keypoint
    # offset d shows as (x_a + x_b - (w - 1)) / 2 = d over the matches
    img = photo("graffiti")
    h, w = img.shape
    turned = np.ascontiguousarray(img[::-1, ::-1])
    params = FeatureParams()
    a, b = detect(img, params), detect(turned, params)
    pairs = cv2.BFMatcher(cv2.NORM_L2, crossCheck=True).match(a.descriptors, b.descriptors)
    ia = np.array([m.queryIdx for m in pairs])
    ib = np.array([m.trainIdx for m in pairs])
    for points, expected in (
        ((a.points, b.points), 0.25),
        ((keypoint_positions(a), keypoint_positions(b)), 0.0),
    ):
        offset = (points[0][ia] + points[1][ib] - [w - 1, h - 1]) / 2
        close = np.linalg.norm(offset, axis=1) < 1.0
        assert close.sum() > 500
        assert np.median(offset[close], axis=0) == pytest.approx([expected, expected], abs=0.02)


def test_windows_must_lie_in_the_part_the_current_image_sees():
    size = (320, 240)
    centre = (159.5, 119.5)
    H = similarity(2.5, 0.0, centre, centre)  # the current sees the middle 128 x 96 pixels
    left_edge = centre[0] - 159.5 / 2.5  # target x of the current image's left border
    y = centre[1]
    inside = left_edge + WINDOW_MARGIN_PX + 1
    # 7 target pixels in are 17.5 current pixels in: the old 15 px margin kept it, though its
    # 17 px Lucas-Kanade window reached 1.5 px past the border into the black
    straddling = left_edge + 7
    ok = trackable(np.array([[inside, y], [straddling, y], [centre[0], y]]), H, size)
    assert ok.tolist() == [True, False, True]


def test_a_zoomed_view_gets_corners_as_dense_as_a_whole_one():
    target, _, H = warped_pair("graffiti", (320, 240), 2.5, 15)
    corners = TargetCorners(target, np.full(target.shape, 255, np.uint8))
    from_whole = trackable(corners.points, H, (320, 240)).sum()
    chosen = corners.select(H, (320, 240))
    assert from_whole < 25  # the corners spread over the whole target: few in a 1/6 view
    assert len(chosen) >= 60 and trackable(chosen, H, (320, 240)).all()
    gaps = np.linalg.norm(chosen[:, None] - chosen[None], axis=2) + 1e9 * np.eye(len(chosen))
    assert gaps.min() >= 3.0


def test_a_further_pass_only_while_the_last_one_converged():
    eye = np.eye(3)
    assert converging(Refinement(eye, True, "", 100, 25, 0.30, 0.10))  # cut to a third
    assert not converging(Refinement(eye, True, "", 100, 25, 0.30, 0.20))  # at the noise
    assert not converging(Refinement(eye, False, "refused", 100, 25, 0.30, 0.10))


def test_a_poor_start_gets_a_second_pass():
    # zoomed 2x and turned: the robust fit is far off, one pass cuts the residual to a third
    target, current, H_true = warped_pair("graffiti3", (320, 240), 2.0, 20)
    camera = Camera.from_fov(320, 240, 60.0)
    est = Estimator(target, camera, EstimatorParams()).estimate(current)
    assert len(est.refinements) == 2 and converging(est.refinements[0])
    one = Estimator(target, camera, EstimatorParams(refine_passes=1)).estimate(current)
    corners = camera.corners()
    assert transfer_distance(est.H_pixels, H_true, corners) < transfer_distance(
        one.H_pixels, H_true, corners
    )


def test_a_refused_pass_leaves_the_robust_fit(monkeypatch):
    import hbvs.vision.refine as refine

    target, current, _ = warped_pair("graffiti", (320, 240), 1.5, 10)
    camera = Camera.from_fov(320, 240, 60.0)

    real_track = refine.track

    def contradicted(target_grey, warped, points):
        # the fitted tracks moved half a pixel, the held-out ones kept still: no residual wins
        src, dst = real_track(target_grey, warped, points)
        held = np.arange(len(src)) % HOLD_OUT_EVERY == HOLD_OUT_EVERY - 1
        out = dst + np.array([0.5, 0.0])
        out[held] = src[held]
        return src, out

    monkeypatch.setattr(refine, "track", contradicted)
    est = Estimator(target, camera, EstimatorParams()).estimate(current)
    (verdict,) = est.refinements  # a refused pass is the last
    assert not verdict.accepted and "held-out" in verdict.reason
    assert np.array_equal(est.H_pixels, est.fit.H)
    assert "refine" in est.timings_s and est.timings_s["refine"] <= est.timings_s["fit"]


def test_estimate_reports_the_pass_it_kept():
    target, current, H_true = warped_pair("chessboard", (320, 240), 1.2, 10)
    camera = Camera.from_fov(320, 240, 60.0)
    est = Estimator(target, camera, EstimatorParams(refine_passes=3)).estimate(current)
    assert 1 <= len(est.refinements) <= 3
    first = est.refinements[0]
    assert first.accepted and first.tracks > 50
    for done in est.refinements[:-1]:
        assert converging(done)  # a further pass only after one that still converged
    assert not converging(est.refinements[-1]) or len(est.refinements) == 3
    assert np.array_equal(est.H_pixels, est.refinements[-1].H)
    corners = camera.corners()
    assert transfer_distance(est.H_pixels, H_true, corners) < transfer_distance(
        est.fit.H, H_true, corners
    )
    unrefined = Estimator(target, camera, EstimatorParams(refine_passes=0)).estimate(current)
    assert unrefined.refinements == ()
