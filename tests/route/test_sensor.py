"""The route's sensor: the key it registers to, how it searches while localising, a live
frame's age in the latency."""

from __future__ import annotations

import time

import numpy as np
import pytest

from hbvs.core.measurement import Measurement
from hbvs.route.progress import Phase, RouteProgress
from hbvs.route.sensor import Frame, RouteSensor


class Counting:
    """Registers view ``j`` with ``inliers[j]`` inliers of 100 matches (0: no match)."""

    def __init__(self, inliers, takes_s=0.0):
        self.inliers = inliers
        self.takes_s = takes_s
        self.calls = []
        self.last_inliers = None

    def view(self, frame, region=None):
        raise AssertionError("views are given")

    def register(self, view, frame):
        self.calls.append(view)
        time.sleep(self.takes_s)
        n = self.inliers[view]
        if not n:
            return Measurement.invalid(frame.t, "no match")
        return Measurement(t=frame.t, valid=True, H=np.eye(3), matches=100, inliers=n)


def _sensor(inliers, prefer=None, age=None, takes_s=0.0):
    """A route sensor of five keys; ``age``: its frames are live, that old when read (s)."""
    progress = RouteProgress(prefer_s=prefer)
    registrar = Counting(inliers, takes_s)

    def grab(t):
        return Frame(t, None, None, None if age is None else time.monotonic() - age)

    s_keys = [0.0, 0.5, 1.0, 1.5, 2.0]
    sensor = RouteSensor(grab, registrar, range(5), progress, s_keys)
    return sensor, registrar, progress


def test_localising_tries_keys_along_the_route_and_stops_at_a_clear_match():
    sensor, registrar, progress = _sensor([0, 90, 95, 0, 0])
    m = sensor.sense(0.0).measurement
    assert registrar.calls == [0, 1] and progress.measured == 1 and m.inliers == 90


def test_localising_anew_starts_near_the_last_known_place():
    sensor, registrar, progress = _sensor([0, 0, 0, 30, 90], prefer=1.9)
    sensor.sense(0.0)
    assert registrar.calls == [4] and progress.measured == 4


def test_without_a_clear_match_every_key_is_tried_and_the_best_chosen():
    sensor, registrar, progress = _sensor([0, 25, 0, 30, 0])
    m = sensor.sense(0.0).measurement
    # 25 is within 80% of the best 30: the first along the route of the two (look-alikes)
    assert registrar.calls == [0, 1, 2, 3, 4] and progress.measured == 1 and m.valid
    none, registrar, _ = _sensor([0, 0, 0, 0, 0])
    assert not none.sense(0.0).measurement.valid


def test_following_registers_the_key_ahead_only_and_a_live_frame_s_age_is_latency():
    """A live frame's latency is its age once registered: its wait before the loop read it and
    the registration's own time (a full registration can outlast a period; the controller
    must know, or it steers on images older than it thinks)."""
    sensor, registrar, progress = _sensor([50, 50, 50, 50, 50], age=0.12, takes_s=0.1)
    progress.phase, progress.ahead = Phase.FOLLOW, 2
    m = sensor.sense(1.0).measurement
    assert registrar.calls == [2] and progress.measured == 2
    assert 0.22 <= m.latency_s < 1.0
    simulated, _, progress = _sensor([50, 50, 50, 50, 50], takes_s=0.01)
    progress.phase, progress.ahead = Phase.FOLLOW, 2
    assert simulated.sense(1.0).measurement.latency_s == 0.0  # lockstep: the loop's own delay


def test_the_live_frames_are_counted_checked_and_a_slow_camera_said_once():
    import warnings

    from hbvs.core.camera import Camera
    from hbvs.core.errors import HbvsWarning, InputError
    from hbvs.route.sensor import LiveGrab

    from ..runtime.test_sensor import TalliedSource

    frame = np.zeros((8, 8), np.uint8)
    grab = LiveGrab(TalliedSource(frame, 3.0), Camera.from_fov(8, 8, 60.0), loop_hz=10.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = [grab(float(t)) for t in range(3)]
    said = [str(w.message) for w in caught if issubclass(w.category, HbvsWarning)]
    assert len(said) == 1 and "slower than the loop's 10 Hz" in said[0]
    assert grab.frames == 3 and [f.t for f in got] == [0.0, 1.0, 2.0]
    other = LiveGrab(TalliedSource(frame, 9.0), Camera.from_fov(16, 8, 60.0), loop_hz=10.0)
    with pytest.raises(InputError, match="camera frame"):
        other(0.0)  # a frame of another size than the calibration: the run ends


def test_homing_registers_to_the_last_key_s_home_view_and_following_to_its_own():
    progress = RouteProgress()
    registrar = Counting({4: 60, "home": 80})
    sensor = RouteSensor(
        lambda t: Frame(t), registrar, range(5), progress, [0, 1, 2, 3, 4], home="home"
    )
    progress.phase, progress.ahead = Phase.FOLLOW, 4
    assert sensor.sense(0.0).measurement.inliers == 60  # the last key's tracking view
    progress.phase = Phase.HOME
    assert sensor.sense(0.1).measurement.inliers == 80 and progress.measured == 4
    assert registrar.calls == [4, "home"]
