"""The follower against exact homographies: where it puts the robot, which key it measures,
how it steers, when it hands over and when it localises anew; the choice among look-alikes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config.route import FollowParams
from hbvs.control.base import Command, Status
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, homography_from_pose, normalise_homography
from hbvs.core.measurement import Measurement
from hbvs.route.folder import Key, Route
from hbvs.route.follow import RouteFollower
from hbvs.route.geometry import relative_pose
from hbvs.route.progress import Phase, RouteProgress, choose_key

CAMERA = Camera.from_fov(640, 480, 60.0)
ALPHA = (float(CAMERA.K[0, 0]), float(CAMERA.K[1, 1]))
WALL_Z = 1.0  # the wall, route frame: z = 1 m


def _route(n_keys=5, spacing=0.15):
    """A straight route north from the origin, a key every ``spacing`` metres."""
    keys = tuple(
        Key(
            i,
            Pose(0.0, spacing * i, 0.0),
            spacing * i,
            planes=(np.array([0, 0, 1 / (WALL_Z - spacing * i)]),),
        )
        for i in range(n_keys)
    )
    s = np.linspace(0.0, spacing * (n_keys - 1), 121)
    path = np.column_stack([np.zeros_like(s), s, np.zeros_like(s)])
    return Route(keys, path, CAMERA)


def _seen(route, progress, pose, t, inliers=200):
    """The measurement of a camera at ``pose`` against the key the progress names."""
    if progress.phase is Phase.LOCALISE:  # as the sensor would: the best match, the nearest
        key = min(route.keys, key=lambda k: abs(k.pose.z - pose.z))
    else:
        key = route.keys[progress.ahead]
    progress.measured = key.index
    rel = relative_pose(key.pose, pose)
    d = WALL_Z - key.pose.z
    H = homography_from_pose(rel, CAMERA.K, d)
    return Measurement(
        t=t,
        valid=True,
        H=normalise_homography(H, CAMERA.principal_point),
        matches=inliers,
        inliers=inliers,
    )


class Homing:
    name = "homing"
    telemetry_fields = ("h",)

    def __init__(self):
        self.seen = []

    def reset(self):
        self.seen.clear()

    def update(self, m):
        self.seen.append(m)
        return Command(0.01, 0.0, Status.RUNNING, "", {"h": 1.0})

    def summary_state(self):
        return {}


def join(f, route, progress, pose, t=0.0):
    """Place the follower: a first look and a confirming one, standing still."""
    first = f.update(_seen(route, progress, pose, t - 0.1))
    assert first.status is Status.HOLD and "confirming" in first.message
    return f.update(_seen(route, progress, pose, t))


def _follower(route=None, **params):
    route = route or _route()
    progress = RouteProgress()
    homing = Homing()
    return (
        RouteFollower(route, FollowParams(**params), homing, progress, ALPHA, 0.5),
        route,
        progress,
        homing,
    )


def test_it_places_the_robot_where_the_homography_says_in_metres():
    f, route, progress, _ = _follower()
    truth = Pose(0.02, 0.05, math.radians(3))
    command = join(f, route, progress, truth)
    tel = command.telemetry
    assert (tel["x_route_m"], tel["z_route_m"]) == pytest.approx((0.02, 0.05), abs=1e-9)
    assert tel["phi_route_deg"] == pytest.approx(3.0)
    assert tel["cross_m"] == pytest.approx(-0.02)  # 2 cm right of the way north
    assert tel["s_m"] == pytest.approx(0.05) and tel["vision"] == 1.0
    assert progress.phase is Phase.FOLLOW and progress.ahead == 1  # key 0 is behind


@pytest.mark.parametrize(("x", "turn"), [(0.02, +1), (-0.02, -1)])
def test_off_the_path_it_turns_back_toward_it_and_drives_on(x, turn):
    f, route, progress, _ = _follower()
    command = join(f, route, progress, Pose(x, 0.05, 0.0))
    assert command.v == pytest.approx(FollowParams().speed_m_s)
    assert math.copysign(1, command.w) == turn  # right of the path (x > 0): turn left (w > 0)
    g, route, progress, _ = _follower()
    on_path = join(g, route, progress, Pose(0.0, 0.05, 0.0))
    assert on_path.w == pytest.approx(0.0, abs=1e-6)


def test_heading_far_off_it_turns_on_the_spot():
    f, route, progress, _ = _follower()
    command = join(f, route, progress, Pose(0.0, 0.05, math.radians(80)))
    assert command.v == 0.0 and command.w < 0


def test_keys_switch_once_passed_by_the_margin_and_never_back():
    f, route, progress, _ = _follower(switch_margin_m=0.02)
    seen = []
    join(f, route, progress, Pose(0.0, 0.05, 0.0))
    for z in [0.05, 0.12, 0.16, 0.18, 0.2]:  # as fast as it drives: the odometry agrees
        f.update(_seen(route, progress, Pose(0.0, z, 0.0), (z - 0.05) / 0.05))
        seen.append(progress.ahead)
    # key 1 is at 0.15: passed (by 2 cm) at 0.17
    assert seen == [1, 1, 1, 2, 2]
    assert f.summary_state()["key_switches"] == 1


def test_a_registration_far_from_the_odometry_is_refused():
    f, route, progress, _ = _follower()
    join(f, route, progress, Pose(0.0, 0.05, 0.0))
    jump = f.update(_seen(route, progress, Pose(0.1, 0.06, 0.0), 0.1))  # 10 cm aside in 0.1 s
    assert jump.telemetry["vision"] == 0.0 and f.summary_state()["registrations_rejected"] == 1
    assert jump.telemetry["x_route_m"] == pytest.approx(0.0, abs=1e-6)  # on odometry


def test_blind_it_follows_odometry_slowed_then_stops_and_localises_anew():
    f, route, progress, _ = _follower(lost_after_s=1.0)
    join(f, route, progress, Pose(0.0, 0.05, 0.0))
    blind = f.update(Measurement.invalid(0.1, "too few matches"))
    assert blind.v == pytest.approx(FollowParams().speed_m_s * FollowParams().slow_factor)
    assert blind.telemetry["z_route_m"] == pytest.approx(0.05 + 0.05 * 0.1)
    for k in range(2, 12):
        last = f.update(Measurement.invalid(0.1 * k, "too few matches"))
    assert last.status is Status.HOLD and "localising anew" in last.message
    assert progress.phase is Phase.LOCALISE and progress.prefer_s == pytest.approx(0.075, abs=0.005)


def test_near_the_end_the_homing_controller_takes_over_on_the_last_key():
    f, route, progress, homing = _follower(homing_distance_m=0.12)
    join(f, route, progress, Pose(0.0, 0.5, 0.0))
    assert progress.phase is Phase.HOME and progress.ahead == 4
    truth = Pose(0.01, 0.55, 0.02)
    command = f.update(_seen(route, progress, truth, 0.1))
    assert command.telemetry["h"] == 1.0 and command.telemetry["route_phase"] == 2.0
    ps = homing.seen[-1].pose_scaled
    rel = relative_pose(route.keys[-1].pose, truth)
    assert (ps.x_over_d * 0.5, ps.z_over_d * 0.5, ps.phi) == pytest.approx(tuple(rel), abs=1e-9)


def test_a_route_with_a_key_without_plane_is_refused():
    route = _route()
    keys = list(route.keys)
    keys[2] = Key(2, keys[2].pose, keys[2].s_m)
    with pytest.raises(ValueError, match=r"keys \[2\] have no plane"):
        _follower(Route(tuple(keys), route.path, CAMERA))


def test_among_look_alikes_the_first_at_the_start_and_the_nearest_when_lost():
    s_keys = [0.0, 0.5, 1.0, 2.8, 3.3]
    candidates = [(0, 100), (3, 105), (4, 30)]  # a loop's start, seen again on lap two
    assert choose_key(candidates, s_keys, None) == 0
    assert choose_key(candidates, s_keys, 2.6) == 3
    assert choose_key([(4, 30), (1, 200)], s_keys, 3.2) == 1  # too few inliers to be a match
    with pytest.raises(ValueError):
        choose_key([], s_keys, None)


def test_it_joins_only_on_two_agreeing_looks_and_searches_one_turn_when_nothing_matches():
    f, route, progress, _ = _follower(search_turn_rate_rad_s=0.5)
    first = f.update(_seen(route, progress, Pose(0.0, 0.05, 0.0), 0.0))
    assert first.status is Status.HOLD and progress.phase is Phase.LOCALISE
    disagree = f.update(_seen(route, progress, Pose(0.06, 0.05, 0.0), 0.1))
    assert disagree.status is Status.HOLD and progress.phase is Phase.LOCALISE
    agree = f.update(_seen(route, progress, Pose(0.06, 0.05, 0.0), 0.2))
    assert agree.status is Status.RUNNING and progress.phase is Phase.FOLLOW
    g, route, progress, _ = _follower(search_turn_rate_rad_s=0.5)
    t, command = 0.0, None
    while t < 20.0:
        command = g.update(Measurement.invalid(t, "no key of the route matches"))
        if command.status is not Status.RUNNING:
            break
        assert command.v == 0.0 and command.w == pytest.approx(0.5)
        t += 0.1
    assert command.status is Status.LOST and t == pytest.approx(2 * math.pi / 0.5, abs=0.15)
