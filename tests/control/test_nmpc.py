"""The model-predictive controller: its homography model, its bounds and its first moves."""

import math

import numpy as np
import pytest

from hbvs.control.base import Status
from hbvs.control.nmpc import NmpcController, NmpcParams, planar_entries
from hbvs.core.geometry import Pose, ScaledPose, homography_from_pose
from hbvs.core.measurement import Measurement
from hbvs.robot.diffdrive import DiffDrive

HFOV = math.radians(60.0)


def _m(x, z, phi_deg, t=0.0, d=0.5):
    pose = ScaledPose(x / d, z / d, math.radians(phi_deg))
    return Measurement(t=t, valid=True, H=np.eye(3), pose_scaled=pose, latency_s=0.0)


@pytest.mark.parametrize("pose", [(0.12, -0.4, 20.0), (-0.2, -0.7, -25.0), (0.0, 0.0, 0.0)])
def test_the_model_s_entries_are_the_homography_s(pose):
    x, z, phi_deg = pose
    H = homography_from_pose(Pose.from_degrees(x, z, phi_deg), np.eye(3), 0.5)
    e11, e13, e31, e33 = planar_entries(x, z, math.radians(phi_deg), 0.5, np.cos, np.sin)
    assert (e11, e13, e31, e33) == pytest.approx((H[0, 0], H[0, 2], H[2, 0], H[2, 2]))
    assert H[1, 1] == pytest.approx(1.0)  # h22: the report's normalisation is a no-op here


def test_the_view_constraint_holds_exactly_inside_the_band():
    from hbvs.control.nmpc import view_margins
    from hbvs.core.geometry import target_bearing

    rng = np.random.default_rng(5)
    band = math.radians(25.0)
    for _ in range(300):
        x, z, phi = rng.uniform(-0.4, 0.4), rng.uniform(-0.9, 0.1), rng.uniform(-1.2, 1.2)
        bearing = target_bearing(ScaledPose(x / 0.5, z / 0.5, phi))
        left, right = view_margins(x, z, phi, 0.5, math.tan(band), np.cos, np.sin)
        assert (min(left, right) >= 0) == (abs(bearing) <= band)


def test_its_first_command_drives_toward_the_target_within_the_wheel_limit():
    drive = DiffDrive()
    c = NmpcController(NmpcParams(predict=False), HFOV, drive.limit)
    cmd = c.update(_m(0.0, -0.4, 0.0))  # straight behind, facing it: forward
    assert cmd.status is Status.RUNNING and cmd.v > 0.05 and abs(cmd.w) < 0.1
    left, right = drive.wheel_speeds(cmd.v, cmd.w)
    assert max(abs(left), abs(right)) <= drive.max_wheel_speed * (1 + 1e-6)
    assert cmd.telemetry["solved"] == 1.0
    # to the right of the axis: it turns left (phi grows, x falls)
    c.reset()
    assert c.update(_m(0.1, -0.4, 0.0)).w > 0


def test_on_exact_poses_the_target_s_centre_stays_inside_the_band():
    from hbvs.core.geometry import target_bearing
    from hbvs.core.unicycle import integrate_unicycle

    drive = DiffDrive()
    p = NmpcParams(predict=False)
    c = NmpcController(p, HFOV, drive.limit)
    pose, worst = Pose.from_degrees(0.2, -0.35, 0.0), 0.0  # needs a sharp turn left
    for k in range(60):
        cmd = c.update(_m(pose.x, pose.z, math.degrees(pose.phi), 0.1 * k))
        pose = integrate_unicycle(pose, cmd.v, cmd.w, 0.1)
        bearing = target_bearing(ScaledPose(pose.x / 0.5, pose.z / 0.5, pose.phi))
        worst = max(worst, abs(math.degrees(bearing)))
    assert worst <= 30.0 - p.fov_margin_deg + 0.5  # within the band (a soft constraint)
    assert math.hypot(pose.x, pose.z) < math.hypot(0.2, -0.35)  # and it went toward the goal


def test_it_stops_within_the_tolerances_and_holds_on_an_invalid_frame():
    c = NmpcController(NmpcParams(), HFOV)
    assert c.update(Measurement.invalid(0.0, "frame dropped")).status is Status.HOLD
    statuses = [c.update(_m(0.0, 0.0, 0.0, 0.1 * k)).status for k in range(3)]
    assert statuses[-1] is Status.CONVERGED
