"""The seed controller: case selection, references, law, filters, start and stop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.control.base import Status
from hbvs.control.filters import SpikeFilter, StopRule, homography_jump
from hbvs.control.seed import (
    SeedController,
    SeedParams,
    cosine_blend,
    psi_sensitivity,
    seed_law,
    select_case,
)
from hbvs.core.geometry import (
    Pose,
    ScaledPose,
    decoupling_inverse,
    decoupling_matrix,
    epipoles_from_pose,
    psi_from_pose,
)
from hbvs.core.measurement import Measurement
from hbvs.core.unicycle import integrate_unicycle

from ..support import ALPHA, NZ_OVER_DPI


def _measure(pose: Pose, t: float = 0.0) -> Measurement:
    from hbvs.core.geometry import outputs_from_pose

    h13, h33 = outputs_from_pose(pose, ALPHA, NZ_OVER_DPI)
    H = np.array([[math.cos(pose.phi), 0, h13], [0, 1, 0], [-math.sin(pose.phi) / ALPHA, 0, h33]])
    e_cx, e_tx = epipoles_from_pose(pose, ALPHA)
    return Measurement(
        t=t,
        valid=True,
        H=H,
        e_cx=e_cx,
        e_tx=e_tx,
        psi=psi_from_pose(pose),
        pose_scaled=ScaledPose(pose.x / 0.5, pose.z / 0.5, pose.phi),
    )


@pytest.mark.parametrize(
    ("pose", "case"),
    [(Pose.from_degrees(0.12, -0.40, 20), 1), (Pose.from_degrees(0.05, -0.50, 5), 2)],
)
def test_case_selection_at_check_poses(pose, case):
    assert select_case(*epipoles_from_pose(pose, ALPHA)) == case
    c = SeedController(SeedParams(), ALPHA)
    c.update(_measure(pose))
    assert c.case == case


def test_case_boundary_is_case_1():
    assert select_case(0.0, -10.0) == 1
    assert select_case(3.0, 2.0) == 2


def test_cosine_blend_end_points_and_rate():
    assert cosine_blend(0.0, 2.0, 1.0, 30.0) == (pytest.approx(2.0), pytest.approx(0.0))
    assert cosine_blend(30.0, 2.0, 1.0, 30.0) == (1.0, 0.0)
    assert cosine_blend(45.0, 2.0, 1.0, 30.0) == (1.0, 0.0)
    t, eps = 11.0, 1e-6
    rate = (cosine_blend(t + eps, 2.0, 1.0, 30.0)[0] - cosine_blend(t - eps, 2.0, 1.0, 30.0)[0]) / (
        2 * eps
    )
    assert cosine_blend(t, 2.0, 1.0, 30.0)[1] == pytest.approx(rate, rel=1e-6)


def test_psi_sensitivity_is_the_derivative_of_psi_along_the_motion():
    pose = Pose.from_degrees(0.12, -0.40, 20)
    d, v = 0.5, 0.03
    eps = 1e-6
    rate = (
        psi_from_pose(integrate_unicycle(pose, v, 0.4, eps))
        - psi_from_pose(integrate_unicycle(pose, v, 0.4, -eps))
    ) / (2 * eps)
    g = psi_sensitivity(ScaledPose(pose.x / d, pose.z / d, pose.phi))
    assert v / d * g == pytest.approx(rate, rel=1e-6)


def test_law_without_psi_feedforward_is_L_inverse():
    p = SeedParams()
    h13, h33 = 120.0, 1.5
    v, w = seed_law(h13, h33, 100.0, 1.4, -3.0, -0.01, p, ALPHA)
    u = np.array([-3.0 + p.k13 * (100.0 - h13), -0.01 + p.k33 * (1.4 - h33)])
    np.testing.assert_allclose([v, w], decoupling_inverse(h13, h33, ALPHA, p.nz_over_dpi) @ u)


def test_law_with_psi_feedforward_solves_for_its_own_psi_rate():
    p = SeedParams()
    pose = Pose.from_degrees(0.12, -0.40, 20)
    h13, h33 = 150.0, 1.6
    beta, g = 700.0, psi_sensitivity(ScaledPose(pose.x / 0.5, pose.z / 0.5, pose.phi))
    v, w = seed_law(h13, h33, 140.0, 1.5, 0.0, -0.02, p, ALPHA, beta, g)
    psi_rate = v / p.wall_distance_estimate_m * g
    u = np.array([beta * psi_rate + p.k13 * (140.0 - h13), -0.02 + p.k33 * (1.5 - h33)])
    np.testing.assert_allclose(decoupling_matrix(h13, h33, ALPHA, p.nz_over_dpi) @ [v, w], u)


def test_references_at_their_anchor_times():
    p = SeedParams()
    start = Pose.from_degrees(0.05, -0.50, 5)  # case 2
    c = SeedController(p, ALPHA)
    m0 = _measure(start)
    cmd0 = c.update(m0)
    assert cmd0.status is Status.RUNNING
    assert cmd0.telemetry["case"] == 2
    assert cmd0.telemetry["h13_ref"] == pytest.approx(m0.h13)
    assert cmd0.telemetry["h33_ref"] == pytest.approx(m0.h33)
    at_t1 = c.update(_measure(start, t=p.t1_s))
    assert at_t1.telemetry["h13_ref"] == pytest.approx(-2 / 3 * m0.h13)
    after_t2 = c.update(_measure(start, t=p.t2_s + 0.1))
    assert after_t2.telemetry["h13_ref"] == 0.0
    assert after_t2.telemetry["h33_ref"] == 1.0


def test_case_1_reference_follows_psi():
    start = Pose.from_degrees(0.12, -0.40, 20)
    c = SeedController(SeedParams(), ALPHA)
    m0 = _measure(start)
    c.update(m0)
    later = Pose.from_degrees(0.06, -0.30, 10)
    cmd = c.update(_measure(later, t=5.0))
    expected = m0.h13 * psi_from_pose(later) / psi_from_pose(start)
    assert cmd.telemetry["h13_ref"] == pytest.approx(expected)


def test_start_at_target_ends_at_once():
    cmd = SeedController(SeedParams(), ALPHA).update(_measure(Pose(0.0, 0.0, 0.0)))
    assert cmd.status is Status.AT_TARGET
    assert (cmd.v, cmd.w) == (0.0, 0.0)
    assert "already at the target" in cmd.message and "epipoles undefined" in cmd.message


def test_pure_rotation_at_the_target_position_fails_clearly():
    cmd = SeedController(SeedParams(), ALPHA).update(_measure(Pose(0.0, 0.0, 0.3)))
    assert cmd.status is Status.FAILED
    assert "epipoles are undefined" in cmd.message


def test_invalid_measurement_holds_still():
    cmd = SeedController(SeedParams(), ALPHA).update(Measurement.invalid(0.0, "target lost"))
    assert cmd.status is Status.HOLD
    assert (cmd.v, cmd.w) == (0.0, 0.0)
    assert cmd.message == "target lost"


def test_stop_rule_needs_consecutive_steps():
    rule = StopRule(0.5, 1e-3, 3)
    assert [rule(0.1, 1.0), rule(0.1, 1.0), rule(2.0, 1.0), rule(0.1, 1.0)] == [False] * 4
    assert [rule(0.1, 1.0), rule(-0.4, 0.9995)] == [False, True]


def _m(H: np.ndarray, t: float = 0.0) -> Measurement:
    return Measurement(t=t, valid=True, H=H)


def test_spike_filter_replaces_a_jump_and_gives_up_after_max_consecutive():
    f = SpikeFilter(threshold=0.1, max_consecutive=2, alpha_x=ALPHA)
    H0 = np.eye(3)
    Hs = np.eye(3)
    Hs[0, 2] = 0.5 * ALPHA  # a jump of 0.5 in K^-1 H K
    assert homography_jump(Hs, H0, ALPHA) == pytest.approx(0.5)
    assert f(_m(H0))[1] is False
    out, spike = f(_m(Hs, 1.0))
    assert spike and out.H is H0 and out.t == 1.0
    assert f(_m(Hs, 2.0))[1] is True
    out, spike = f(_m(Hs, 3.0))  # third in a row: accepted as real
    assert not spike and out.H is Hs


def test_spike_filter_can_be_disabled():
    f = SpikeFilter(threshold=0.0, max_consecutive=3, alpha_x=ALPHA)
    f(_m(np.eye(3)))
    far = np.eye(3) * 5
    assert f(_m(far))[0].H is far


def test_params_reject_t1_after_t2():
    with pytest.raises(ValueError, match="t1_s"):
        SeedParams(t1_s=40.0, t2_s=30.0)
