"""The front end on rendered images of known poses: homography, epipoles three ways."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.core.errors import EstimationError, InputError
from hbvs.core.geometry import (
    Pose,
    homography_from_pose,
    normalise_homography,
    psi_from_pose,
    transfer_distance,
)
from hbvs.vision.estimator import Estimator, EstimatorParams, NormalTracker, estimate_pair
from hbvs.vision.rig import RigParams

from ..scenes import CAMERA, RIG, STARTS, image

TARGET = Pose(0.0, 0.0, 0.0)


def _closed_form(pose: Pose, tilt_deg: float = 0.0, d: float = 0.5) -> np.ndarray:
    from hbvs.core.geometry import plane_normal

    H = homography_from_pose(pose, CAMERA.K, d, plane_normal(math.radians(tilt_deg)))
    return H / H[2, 2]


@pytest.fixture(scope="module")
def wall_estimator():
    return Estimator(image("wall", TARGET), CAMERA, EstimatorParams())


@pytest.mark.parametrize("pose", STARTS, ids=str)
def test_homography_of_rendered_views_matches_the_closed_form(wall_estimator, pose):
    est = wall_estimator.estimate(image("wall", pose))
    m = est.measurement
    assert m.valid, m.reason
    H = _closed_form(pose)
    # transferred points (the image corners) within 0.5 px
    corners = CAMERA.corners()
    err = transfer_distance(est.H_pixels, H, corners)
    assert err < 0.5
    Hn = normalise_homography(H, CAMERA.principal_point)
    assert m.h13 == pytest.approx(Hn[0, 2], abs=0.5)
    assert m.h33 == pytest.approx(Hn[2, 2], rel=2e-3)
    # the homography epipole source: phi and psi within 0.3 deg
    assert math.degrees(abs(m.pose_scaled.phi - pose.phi)) < 0.3
    assert math.degrees(abs(m.psi - psi_from_pose(pose))) < 0.3
    assert m.matches >= m.inliers >= 100


def test_target_against_itself_has_no_epipoles(wall_estimator):
    m = wall_estimator.measure(image("wall", TARGET), 0.0)
    assert (
        m.valid and m.h13 == pytest.approx(0.0, abs=0.2) and m.h33 == pytest.approx(1.0, abs=1e-3)
    )
    assert math.isnan(m.e_tx) and "target position" in m.epipole_reason


@pytest.mark.slow
def test_tilted_wall_normal_is_learnt_from_the_frames():
    tilt = 15.0
    est = Estimator(image("wall", TARGET, tilt), CAMERA, EstimatorParams())
    # a path that crosses the target's axis: the spurious candidate moves, the true one stays
    path = [Pose.from_degrees(0.12 - 0.05 * k, -0.40 + 0.05 * k, 20 - 8 * k) for k in range(5)]
    results = [est.estimate(image("wall", p, tilt)) for p in path]
    for p, r in zip(path[2:], results[2:], strict=True):
        assert math.degrees(r.wall_tilt) == pytest.approx(tilt, abs=0.5)
        assert math.degrees(abs(r.measurement.pose_scaled.phi - p.phi)) < 0.3
        assert math.degrees(abs(r.measurement.psi - psi_from_pose(p))) < 0.3


@pytest.mark.slow
def test_straight_approach_keeps_the_prior_normal():
    # along a straight approach the spurious candidate stays steady too: the prior decides
    est = Estimator(image("wall", TARGET), CAMERA, EstimatorParams())
    path = [Pose.from_degrees(0.12 - 0.02 * k, -0.40 + 0.04 * k, 20 - 2 * k) for k in range(4)]
    for p in path:
        r = est.estimate(image("wall", p))
        assert abs(math.degrees(r.wall_tilt)) < 0.3
        assert math.degrees(abs(r.measurement.psi - psi_from_pose(p))) < 0.3


def test_known_tilt_prior_is_used_from_the_first_frame():
    est = Estimator(
        image("wall", TARGET, 15.0),
        CAMERA,
        EstimatorParams(wall_tilt_deg=15.0, estimate_normal=False),
    )
    pose = STARTS[0]
    m = est.measure(image("wall", pose, 15.0), 0.0)
    assert math.degrees(abs(m.psi - psi_from_pose(pose))) < 0.3


def test_normal_tracker_picks_the_constant_candidate():
    tr = NormalTracker(prior_ratio=0.0)
    true = math.tan(math.radians(15))

    def frame(spurious_deg):
        return [(0.3, math.tan(math.radians(spurious_deg))), (0.2, true)]

    # one frame: the candidate nearer the prior
    assert tr.update(frame(-7)) == pytest.approx(math.tan(math.radians(-7)))
    assert tr.update(frame(-7.2)) == pytest.approx(math.tan(math.radians(-7)))  # same view: skipped
    # two views cannot be decisive: the chain nearer the prior (its median)
    assert tr.update(frame(-3)) == pytest.approx(math.tan(math.radians(-5)))
    assert tr.update(frame(2)) == pytest.approx(true)  # three views, one chain steady: decisive


def test_normal_tracker_is_not_swayed_by_one_noisy_frame():
    """A wall facing the target (prior right): a noisy late frame must not move the estimate."""
    tr = NormalTracker(prior_ratio=0.0)
    frames = [(0.05, -8.5), (-0.18, -7.5), (-0.18, -6.45), (-0.65, -5.42), (-0.71, -4.22)]
    frames += [(0.5, -5.44), (0.46, -2.7), (2.64, -4.29)]  # the last: near the goal, noisy
    for a, b in frames:
        est = tr.update([(0.0, math.tan(math.radians(a))), (0.0, math.tan(math.radians(b)))])
    assert abs(math.degrees(math.atan(est))) < 0.3


def test_fundamental_is_refused_on_a_planar_scene(wall_estimator):
    est = Estimator(image("wall", TARGET), CAMERA, EstimatorParams(epipoles="fundamental"))
    m = est.measure(image("wall", STARTS[0]), 0.0)
    assert m.valid  # the homography is fine
    assert math.isnan(m.e_cx) and math.isnan(m.psi)
    assert "lie on one plane" in m.epipole_reason


@pytest.mark.slow
def test_fundamental_on_a_scene_with_depth():
    est = Estimator(image("two planes", TARGET), CAMERA, EstimatorParams(epipoles="fundamental"))
    poses = [STARTS[0], STARTS[1], STARTS[2], Pose.from_degrees(-0.15, -0.35, -20)]
    errors = []
    for pose in poses:
        m = est.measure(image("two planes", pose), 0.0)
        assert math.isfinite(m.psi), m.epipole_reason
        errors.append(math.degrees(abs(m.psi - psi_from_pose(pose))))
    assert max(errors) < 1.0, errors


@pytest.mark.slow
def test_rig_epipoles_within_a_degree():
    params = EstimatorParams(epipoles="rig", rig=RigParams(every=1, **RIG))
    est = Estimator(image("rig", TARGET), CAMERA, params)
    # features on the board are masked out of the target
    c, r = RIG["cols"], RIG["rows"]
    grid = est.rig.target_corners.reshape(r, c, 2)
    inside = (
        (est.target.points[:, 0] > grid[..., 0].min())
        & (est.target.points[:, 0] < grid[..., 0].max())
        & (est.target.points[:, 1] > grid[..., 1].min())
        & (est.target.points[:, 1] < grid[..., 1].max())
    )
    assert not inside.any()
    for pose in STARTS:
        m = est.measure(image("rig", pose), 0.0)
        assert math.isfinite(m.psi), m.epipole_reason
        assert math.degrees(abs(m.psi - psi_from_pose(pose))) < 1.0


@pytest.mark.slow
def test_rig_is_computed_every_nth_frame_and_held_between():
    params = EstimatorParams(epipoles="rig", rig=RigParams(every=3, **RIG))
    est = Estimator(image("rig", TARGET), CAMERA, params)
    psis = [est.measure(image("rig", p), 0.0).psi for p in STARTS[:4]]
    assert psis[1] == psis[0] and psis[2] == psis[0]
    assert psis[3] != psis[0]
    assert math.degrees(abs(psis[3] - psi_from_pose(STARTS[3]))) < 1.0


@pytest.mark.slow
def test_rig_missing_from_the_target_is_an_error():
    with pytest.raises(EstimationError, match="rig was not found"):
        Estimator(image("wall", TARGET), CAMERA, EstimatorParams(epipoles="rig"))


def test_blank_and_unrelated_images():
    blank = np.full((480, 640), 128, np.uint8)
    with pytest.raises(EstimationError, match="too little texture"):
        Estimator(blank, CAMERA, EstimatorParams())
    with pytest.raises(EstimationError, match="too little texture"):
        estimate_pair(image("wall", TARGET), blank, CAMERA)
    rng = np.random.default_rng(0)
    noise = rng.integers(0, 255, (480, 640), dtype=np.uint8)
    with pytest.raises(EstimationError, match="too few"):
        estimate_pair(image("wall", TARGET), noise, CAMERA)


def test_wrong_image_size_is_reported():
    with pytest.raises(InputError, match="calibration is for 640x480"):
        estimate_pair(image("wall", TARGET), np.zeros((240, 320), np.uint8), CAMERA)
    est = Estimator(image("wall", TARGET), CAMERA, EstimatorParams())
    m = est.measure(np.zeros((240, 320), np.uint8), 1.0)
    assert not m.valid and "320x240" in m.reason


def test_orb_front_end_works_too():
    params = EstimatorParams(features={"detector": "orb", "max_features": 3000})
    est = estimate_pair(image("wall", TARGET), image("wall", STARTS[1]), CAMERA, params)
    H = _closed_form(STARTS[1])
    corners = CAMERA.corners()
    err = transfer_distance(est.H_pixels, H, corners)
    assert err < 2.0
