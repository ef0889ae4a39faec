"""The tracking front end: close to SIFT every frame along a path, checked against the target,
re-anchoring when needed, and never a stale homography when the target is lost and found again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, homography_from_pose, transfer_distance, transfer_points
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.vision.estimator import Estimator, EstimatorParams
from hbvs.vision.guard import HOLD_OUT_EVERY
from hbvs.vision.params import TrackingParams
from hbvs.vision.refine import TargetCorners, refine_passes
from hbvs.vision.tracking import TrackingEstimator, make_estimator, motion_px, predict

from ..scenes import CAMERA, image, wall_renderer
from .test_refine import warped_pair

TARGET = Pose(0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def path_frames():
    path = [
        Pose.from_degrees(0.12 * (1 - s), -0.40 * (1 - s), 20 * (1 - s))
        for s in np.linspace(0, 0.9, 60)
    ]
    return path, [image("wall", p) for p in path]


@pytest.fixture(scope="module")
def room():
    """A renderer of the default room (the target wall and four other textured surfaces)."""
    cfg = resolve_config(overrides={"scene": {"room": {"enabled": True}}})
    camera = build_camera(cfg)
    renderer = Renderer(
        build_scene(cfg).scene, camera, SensorEffects(noise_std=2.0), np.random.default_rng(3)
    )
    return renderer, renderer.render(TARGET)


def _visible_error(H: np.ndarray, pose: Pose) -> float:
    """Largest error (pixels) of ``H`` over the target points that ``pose`` shows."""
    u, v = np.meshgrid(np.linspace(0, CAMERA.width - 1, 17), np.linspace(0, CAMERA.height - 1, 13))
    grid = np.column_stack([u.ravel(), v.ravel()])
    truth = homography_from_pose(pose, CAMERA.K, 0.5)
    seen = transfer_points(truth, grid)
    shown = CAMERA.contains(seen)
    return float(np.max(np.linalg.norm(transfer_points(H, grid[shown]) - seen[shown], axis=1)))


@pytest.mark.slow
def test_tracking_stays_within_a_pixel_of_sift_every_frame(path_frames):
    path, frames = path_frames
    sift = Estimator(image("wall", TARGET), CAMERA, EstimatorParams())
    trk = TrackingEstimator(image("wall", TARGET), CAMERA, EstimatorParams())
    corners = CAMERA.corners()
    diffs, truth = [], []
    for p, img in zip(path, frames, strict=True):
        a, b = sift.estimate(img), trk.estimate(img)
        assert b.measurement.valid
        diffs.append(transfer_distance(a.H_pixels, b.H_pixels, corners))
        H = homography_from_pose(p, CAMERA.K, 0.5)
        truth.append(transfer_distance(b.H_pixels, H, corners))
    assert max(diffs) < 1.0
    assert np.mean(truth) < 0.5
    # matched in full once, at the start; checked against the target at least every 15 frames
    assert trk.anchors == 1
    assert trk.checks >= len(frames) // 15 - 1


@pytest.mark.slow
def test_tracking_reanchors_when_tracking_fails(path_frames):
    _, frames = path_frames
    trk = TrackingEstimator(
        image("wall", TARGET), CAMERA, EstimatorParams(), TrackingParams(reanchor_every=1000)
    )
    trk.estimate(frames[0])
    assert trk.anchors == 1
    trk.estimate(frames[1])
    assert trk.anchors == 1  # tracked
    noise = np.random.default_rng(0).integers(0, 255, frames[2].shape, dtype=np.uint8)
    est = trk.estimate(noise)  # nothing to track: re-anchor, which fails honestly
    assert trk.anchors == 2 and not est.measurement.valid and est.H_pixels is None
    assert not trk.tracking_target
    assert trk.estimate(frames[3]).measurement.valid and trk.anchors == 3


@pytest.mark.slow
def test_target_lost_and_found_again_in_a_room(room):
    """Turning away from the target to a wall of print that is not it, and back: every frame
    is either right about the target where it is in view, or invalid; after the frames without
    the target the tracker anchors afresh and is right again, then tracks without matching."""
    renderer, target = room
    trk = TrackingEstimator(target, CAMERA, EstimatorParams())
    away = [Pose.from_degrees(0.05, -0.35, phi) for phi in np.arange(10.0, 100.0, 3.0)]
    back = [Pose.from_degrees(0.05, -0.35, phi) for phi in (15.0, 14.0, 13.0, 12.0)]
    valid, lost = [], 0
    for pose in away:
        est = trk.estimate(renderer.render(pose))
        if est.measurement.valid:
            assert _visible_error(est.H_pixels, pose) < 2.0, pose
            valid.append(pose)
        else:
            assert est.H_pixels is None  # nothing of the old homography is handed on
            lost += 1
    assert valid and valid[0] == away[0]  # tracked while the target was in view
    assert lost >= 10  # facing the side wall, the target is not seen, however textured it is
    assert not trk.tracking_target
    anchors = trk.anchors
    first = trk.estimate(renderer.render(back[0]))
    assert first.measurement.valid and trk.anchors == anchors + 1  # anchored afresh
    assert _visible_error(first.H_pixels, back[0]) < 1.0
    for pose in back[1:]:
        est = trk.estimate(renderer.render(pose))
        assert est.measurement.valid and _visible_error(est.H_pixels, pose) < 1.0
    assert trk.anchors == anchors + 1  # then tracked


@pytest.mark.slow
def test_a_jump_gives_the_new_view_not_the_old_one(path_frames):
    """Carried 15 cm and turned between two frames (the target still in view): the estimate is
    of the new view, however the tracker gets there."""
    path, frames = path_frames
    trk = TrackingEstimator(image("wall", TARGET), CAMERA, EstimatorParams())
    for img in frames[:3]:
        trk.estimate(img)
    jumped = Pose.from_degrees(-0.05, -0.30, -8.0)
    est = trk.estimate(image("wall", jumped))
    assert est.measurement.valid
    truth = homography_from_pose(jumped, CAMERA.K, 0.5)
    assert transfer_distance(est.H_pixels, truth, CAMERA.corners()) < 1.0
    old = homography_from_pose(path[2], CAMERA.K, 0.5)
    assert transfer_distance(est.H_pixels, old, CAMERA.corners()) > 50.0


def test_at_rest_each_frame_is_its_own_estimate():
    """A camera standing still: each frame is registered to the target (no frame-to-frame
    tracks, which would hand on the last estimate's error), so the estimates scatter as much
    as independent ones do and their mean is as close to the truth as that scatter says."""
    renderer = wall_renderer()
    pose = Pose.from_degrees(0.004, -0.01, 0.3)
    trk = TrackingEstimator(image("wall", TARGET), CAMERA, EstimatorParams())
    h13 = []
    for k in range(14):
        img = renderer.render(pose, rng=np.random.default_rng(500 + k))
        h13.append(trk.estimate(img).measurement.h13)
    at_rest = np.array(h13[2:])
    assert trk.checks >= len(at_rest)  # every frame at rest registered to the target
    steps = np.diff(at_rest)
    assert np.all(steps != 0.0)  # no estimate repeats the last one
    # independent estimates: successive differences scatter sqrt(2) times the estimates
    assert np.std(steps) > 1.0 * np.std(at_rest)


def test_matches_and_inliers_agree_for_drawing(path_frames):
    """The video panel draws ``matches.current[fit.inliers]``: on tracked and on checked frames
    the mask indexes the matches it came with."""
    _, frames = path_frames
    trk = TrackingEstimator(
        image("wall", TARGET), CAMERA, EstimatorParams(), TrackingParams(reanchor_every=3)
    )
    for img in frames[:5]:
        est = trk.estimate(img)
        assert len(est.fit.inliers) == len(est.matches.current)
        assert est.matches.current[est.fit.inliers].shape[1] == 2
    assert trk.checks >= 1


def test_prediction_repeats_the_last_motion_but_not_a_jump():
    H0 = homography_from_pose(Pose.from_degrees(0.0, -0.3, 0.0), CAMERA.K, 0.5)
    H1 = homography_from_pose(Pose.from_degrees(0.0, -0.3, 1.0), CAMERA.K, 0.5)
    H2 = homography_from_pose(Pose.from_degrees(0.0, -0.3, 2.0), CAMERA.K, 0.5)
    corners = CAMERA.corners()
    assert transfer_distance(predict(H1, H0, corners), H2, corners) < 0.05
    assert predict(H1, None, corners) is H1
    far = homography_from_pose(Pose.from_degrees(0.0, -0.3, 30.0), CAMERA.K, 0.5)
    assert motion_px(far, H0, corners) > 150.0
    assert predict(far, H0, corners) is far  # a jump: no motion to extrapolate
    assert motion_px(H1, H1, corners) == 0.0 and math.isinf(motion_px(H1, None, corners))


def test_frontend_is_selectable_and_tracking_is_the_default():
    assert isinstance(
        make_estimator(image("wall", TARGET), CAMERA, EstimatorParams()), TrackingEstimator
    )
    features = EstimatorParams(frontend="features")
    assert type(make_estimator(image("wall", TARGET), CAMERA, features)) is Estimator


def _zoomed_start():
    """Graffiti zoomed 2.5x and turned 15 deg (320 x 240), and a start a half pixel off."""
    target, current, H_true = warped_pair("graffiti", (320, 240), 2.5, 15)
    shift = np.array([[1.0, 0.0, 0.4], [0.0, 1.0, -0.3], [0.0, 0.0, 1.0]])
    start = shift @ H_true
    camera = Camera.from_fov(320, 240, 60.0)
    return TrackingEstimator(target, camera, EstimatorParams()), target, current, H_true, start


def test_registration_is_the_refinement_and_right_when_zoomed_in():
    """Registering a frame to the target is the full front end's refinement itself: the same
    homography as its passes on the same inputs, and, zoomed in, corners chosen in target pixels
    (a margin counted in the current image lets their windows straddle the black border of the
    warped frame: 1.7 px off here)."""
    trk, target, current, H_true, start = _zoomed_start()
    fit, matches = trk._register(current, start)
    assert transfer_distance(fit.H, H_true, trk.camera.corners()) < 0.4
    corners = TargetCorners(target, np.full(target.shape, 255, np.uint8))
    passes = refine_passes(
        corners, current, start, 15, EstimatorParams().refine_passes, strict=False
    )
    assert np.array_equal(fit.H, passes[-1].H)
    assert np.array_equal(matches.target, passes[-1].target_points)


def test_registration_keeps_the_start_the_held_out_tracks_favour(monkeypatch):
    """The held-out guard judges a registration as it judges a refinement; at rest (no guard)
    the frame's own tracks decide."""
    import hbvs.vision.refine as refine

    trk, _, current, _, start = _zoomed_start()
    real_track = refine.track

    def contradicted(target_grey, warped, points):
        # the fitted tracks moved half a pixel, the held-out ones kept still: no residual wins
        src, dst = real_track(target_grey, warped, points)
        held = np.arange(len(src)) % HOLD_OUT_EVERY == HOLD_OUT_EVERY - 1
        out = dst + np.array([0.5, 0.0])
        out[held] = src[held]
        return src, out

    monkeypatch.setattr(refine, "track", contradicted)
    guarded, _ = trk._register(current, start)
    assert np.array_equal(guarded.H, start)
    at_rest, _ = trk._register(current, start, guard=False)
    assert not np.allclose(at_rest.H, start, atol=1e-3)
