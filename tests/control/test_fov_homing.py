"""The FOV homing controller: geometry, phases, limits, and closed-loop homing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.control.base import Status
from hbvs.control.fov_homing import FovHomingController, FovHomingParams, Phase
from hbvs.control.telemetry import PHASE_CODES
from hbvs.core.geometry import ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.record.runlog import read_log
from hbvs.robot.diffdrive import DiffDrive
from hbvs.sim.run import simulate

HFOV = math.radians(60)


def _m(x, z, phi_deg, t=0.0):
    pose = ScaledPose(x / 0.5, z / 0.5, math.radians(phi_deg))
    return Measurement(t=t, valid=True, H=np.eye(3), pose_scaled=pose)


def test_target_bearing_and_heading_band():
    c = FovHomingController(FovHomingParams(), HFOV)
    # the report's start, turned 20 deg to the left: the target centre is to the right
    p = ScaledPose(0.24, -0.8, math.radians(20))
    b = c.target_bearing(p)
    assert math.degrees(b) == pytest.approx(20 - math.degrees(math.atan2(0.24, 1.8)), abs=1e-9)
    lo, hi = c.heading_band(p)
    centre = math.degrees((lo + hi) / 2)
    assert centre == pytest.approx(math.degrees(math.atan2(0.24, 1.8)))
    assert math.degrees(hi - lo) == pytest.approx(2 * (30 - c.params.fov_margin_deg))


def test_approach_steers_towards_the_axis_within_limits():
    p = FovHomingParams()
    c = FovHomingController(p, HFOV)
    cmd = c.update(_m(0.1, -0.5, 0.0))
    assert cmd.status is Status.RUNNING and c.phase is Phase.APPROACH
    assert 0 < cmd.v <= p.v_max_m_s
    assert cmd.w > 0  # right of the axis: turn left
    assert abs(cmd.w) <= p.w_max_rad_s


def test_target_far_outside_the_band_turns_in_place():
    c = FovHomingController(FovHomingParams(), HFOV)
    cmd = c.update(_m(0.0, -0.4, 40.0))
    assert cmd.v == 0.0 and cmd.w < 0


def _settle(c, x, z, phi_deg, t0=1.0, noise=0.0, seed=0):
    """Feed frames while the controller settles; returns the command that ends the settle."""
    rng = np.random.default_rng(seed)
    for k in range(100):
        dx, dz = rng.normal(0.0, noise, 2) if noise else (0.0, 0.0)
        cmd = c.update(_m(x + dx, z + dz, phi_deg, t0 + 0.1 * k))
        if c.phase is not Phase.SETTLE:
            c.t_next = t0 + 0.1 * (k + 1)  # the time of the next frame, for the test
            return cmd
    raise AssertionError("the settle never ended")


def test_arriving_it_stands_still_then_a_lateral_error_is_shifted_away():
    c = FovHomingController(FovHomingParams(), HFOV)
    c.update(_m(0.005, -0.3, 0.0))
    cmd = c.update(_m(0.005, -0.001, 0.0))
    assert c.phase is Phase.SETTLE and (cmd.v, cmd.w) == (0.0, 0.0)
    cmd = _settle(c, 0.005, -0.001, 0.0)  # 5 mm beside it: a shift, first a turn in place
    assert c.phase is Phase.TURN and c.reversals == 0 and c.corrections == 1
    assert cmd.v == 0.0 and cmd.w < 0  # x > 0: it backs up heading right, -atan(x / b)


def test_a_lateral_error_no_approach_can_remove_makes_it_reverse_at_once():
    # 30 mm beside the target 1 mm short of its depth: more than a shift fixes, so it backs up
    # without standing still first; so too 0.2 m beside it 0.3 m away (beyond the widest
    # heading that keeps the target in view)
    for x, z in ((0.03, -0.001), (0.2, -0.3)):
        c = FovHomingController(FovHomingParams(), HFOV)
        cmd = c.update(_m(x, z, 0.0))
        assert c.phase is Phase.REVERSE and c.reversals == 1 and cmd.v < 0
    c = FovHomingController(FovHomingParams(), HFOV)
    assert c.update(_m(0.1, -0.3, 0.0)).v > 0 and c.phase is Phase.APPROACH  # within reach


def test_settled_past_the_target_it_reverses_behind_it_instead_of_approaching_forward():
    """An approach only drives forward: 3 cm past the target's depth (a robot that arrived
    moving, as a route's homing does), the endgame backs up behind the target first."""
    c = FovHomingController(FovHomingParams(), HFOV)
    c.update(_m(0.0, 0.03, 0.0))
    cmd = _settle(c, 0.0, 0.03, 0.0)
    assert c.phase is Phase.REVERSE and c.reversals == 1 and cmd.v < 0
    for z in (0.03, 0.0, -0.03):  # it keeps backing up, past the target and behind it
        assert c.update(_m(0.0, z, 0.0, c.t_next)).v < 0
        c.t_next += 0.1


@pytest.mark.parametrize("start", [(0.0, 0.03, 0.0), (0.0, 0.10, -5.0), (0.02, 0.05, 5.0)])
def test_homes_from_past_the_target(tmp_path, start):
    x, z, phi = start
    cfg = resolve_config(
        overrides={"fidelity": "points", "start": {"x_m": x, "z_m": z, "phi_deg": phi}}
    )
    s = simulate(cfg, tmp_path, figures=False)
    assert s["stop_reason"] == "converged" and s["reversals"] >= 1
    assert s["final_error"]["position_m"] <= 0.001 and s["final_error"]["heading_deg"] <= 0.15


def test_a_small_lateral_error_is_shifted_away_heading_first():
    c = FovHomingController(FovHomingParams(), HFOV)
    c.update(_m(0.0, -0.3, 0.0))
    c.update(_m(0.002, -0.001, 0.0))
    cmd = _settle(c, 0.002, -0.001, 0.0)
    assert c.phase is Phase.TURN and c.corrections == 1
    cmd = c.update(_m(0.002, -0.001, 0.0, c.t_next))
    # right of the axis: backing up turned to the right (negative heading) removes x
    assert cmd.v == 0.0 and cmd.w < 0


def test_at_the_noise_limit_it_stops_and_says_where():
    c = FovHomingController(FovHomingParams(), HFOV)
    c.update(_m(0.0, -0.3, 0.0))
    c.update(_m(0.0, -0.001, 0.0))
    # 0.2 mm of noise around a pose 0.05 mm from the target: nothing worth correcting
    cmd = _settle(c, 5e-5, 0.0, 0.0, noise=2e-4)
    assert cmd.status is Status.CONVERGED and c.phase is Phase.DONE
    assert "noise limit" in cmd.message and (cmd.v, cmd.w) == (0.0, 0.0)
    assert c.update(_m(0.01, -0.1, 5.0, 9.0)).status is Status.CONVERGED  # it stays ended


def test_a_residual_above_the_noise_limit_is_corrected():
    c = FovHomingController(FovHomingParams(), HFOV)
    c.update(_m(0.0, -0.3, 0.0))
    c.update(_m(0.0, -0.001, 0.0))
    _settle(c, 0.0, -0.001, 0.0, noise=2e-4)  # 1 mm short: a creep forward
    assert c.phase is Phase.DRIVE and c.corrections == 1
    assert c.update(_m(0.0, -0.001, 0.0, c.t_next)).v > 0


def test_at_target_and_invalid():
    p = FovHomingParams()
    c = FovHomingController(p, HFOV)
    frames = p.endgame.settle_frames
    statuses = [c.update(_m(0.0, 0.0, 0.0, 0.1 * k)).status for k in range(frames)]
    assert statuses[-1] is Status.AT_TARGET and set(statuses[:-1]) == {Status.RUNNING}
    c = FovHomingController(FovHomingParams(), HFOV)
    cmd = c.update(Measurement.invalid(0.0, "frame dropped"))
    assert cmd.status is Status.HOLD and (cmd.v, cmd.w) == (0.0, 0.0)


@pytest.mark.parametrize(
    "start",
    [(0.12, -0.40, 20.0), (0.05, -0.50, 5.0), (0.25, -0.20, -10.0), (-0.25, -0.80, -30.0)],
)
@pytest.mark.slow
def test_homes_in_points_mode_with_the_target_in_view(tmp_path, start):
    x, z, phi = start
    cfg = resolve_config(
        overrides={
            "fidelity": "points",
            "start": {"x_m": x, "z_m": z, "phi_deg": phi},
            "loop": {"duration_s": 120},
        }
    )
    s = simulate(cfg, tmp_path, figures=False)
    assert s["controller"] == "fov_homing" and s["stop_reason"] == "converged"
    # at the noise limit: well inside the old 5 mm / 0.2 deg tolerance
    assert s["final_error"]["position_m"] <= 0.001 and s["final_error"]["heading_deg"] <= 0.15
    assert s["target_in_view"] and s["steps_without_measurement"] == 0
    log = read_log(tmp_path / "log.csv")
    v, w = np.array(log["v"], float), np.array(log["w"], float)
    robot = DiffDrive()
    wheels = np.abs([robot.wheel_speeds(a, b) for a, b in zip(v, w, strict=True)])
    assert wheels.max() <= robot.max_wheel_speed + 1e-9  # the log's digits
    # no oscillation at the end: from the first settle on (the robot at the target's depth)
    # v and w change sign only a few times (a shift turns one way and back, backs up and
    # drives in)
    phase = np.array([float(c) if c != "" else np.nan for c in log["phase"]])
    first = int(np.argmax(phase == PHASE_CODES.code(Phase.SETTLE)))
    assert first > 0
    for u in (v[first:], w[first:]):
        signs = np.sign(u[np.abs(u) > 1e-6])
        assert np.sum(np.diff(signs) != 0) <= 4


def test_improved_is_an_alias():
    cfg = resolve_config(overrides={"fidelity": "model", "controller": {"name": "improved"}})
    assert simulate(cfg, None, figures=False)["controller"] == "fov_homing"


def test_a_fast_run_on_stepper_wheels_stays_within_their_limit(tmp_path):
    # near the wheel limit on the e-puck's whole steps: every step/s command an integer within
    # 1000, and the run as quick as the issue asks (report's start: within 8 s)
    cfg = resolve_config(overrides={"fidelity": "points", "robot": {"whole_steps": True}})
    s = simulate(cfg, tmp_path, figures=False)
    assert s["stop_reason"] == "converged" and s["reached_target"]
    assert s["sim_time_s"] <= 8.0
    log = read_log(tmp_path / "log.csv")
    robot = DiffDrive()
    v, w = np.array(log["v"], float), np.array(log["w"], float)
    steps = np.array([robot.to_steps(a, b) for a, b in zip(v, w, strict=True)])
    assert np.abs(steps).max() <= robot.max_steps_per_s + 1e-6
    assert np.abs(steps).max() >= 0.9 * robot.max_steps_per_s  # it does drive near the limit
    assert np.allclose(steps, np.round(steps), atol=1e-4)
