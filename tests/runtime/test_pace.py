"""The pace a run achieves: period, latency, the minimum rate; and a controller that adapts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.control.fov_homing import FovHomingController, FovHomingParams
from hbvs.core.geometry import ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.record.runlog import read_log
from hbvs.runtime.pace import WINDOW, Pace
from hbvs.sim.run import simulate


def test_rate_and_latency_are_measured():
    pace = Pace()
    for k in range(11):
        assert pace.step(0.5 * k, 0.4 + 0.01 * (k % 3)) == ""
    s = pace.summary()
    assert s["achieved_rate_hz"] == pytest.approx(2.0)
    assert s["latency_median_s"] == pytest.approx(0.41) and s["latency_p90_s"] >= 0.41


def test_below_the_minimum_rate_it_says_so_once_a_window_is_seen():
    pace = Pace(min_rate_hz=0.5)
    messages = [pace.step(3.0 * k, 0.0) for k in range(WINDOW + 1)]
    assert messages[:-1] == [""] * WINDOW  # a window of periods first
    assert "0.33 Hz, below the minimum 0.5 Hz" in messages[-1] and "min_rate_hz" in messages[-1]
    fast = Pace(min_rate_hz=0.5)
    assert all(fast.step(0.5 * k, 0.0) == "" for k in range(50))


def _m(t, latency):
    pose = ScaledPose(0.2, -0.8, 0.1)
    return Measurement(t=t, valid=True, H=np.eye(3), pose_scaled=pose, latency_s=latency)


def test_the_homing_law_slows_down_as_a_whole_for_the_dead_time():
    p = FovHomingParams()
    fast, slow = FovHomingController(p, math.radians(60)), FovHomingController(p, math.radians(60))
    for k in range(6):
        a = fast.update(_m(0.1 * k, 0.1))  # 10 Hz, one sample of delay: full speed
        b = slow.update(_m(0.5 * k, 0.4))  # 2 Hz, 0.4 s old images
    assert fast.pace == 1.0
    dead = 0.4 + 0.25
    assert slow.pace == pytest.approx(p.dead_time_gain / (dead * p.k_phi))
    # the same geometry, slower: the command's curvature is kept
    assert b.v == pytest.approx(slow.pace * a.v) and b.w == pytest.approx(slow.pace * a.w)


@pytest.mark.parametrize("rate", [10.0, 2.0])
def test_a_slow_sampled_loop_homes_without_shaking(tmp_path, rate):
    cfg = resolve_config(
        overrides={"fidelity": "points", "loop": {"rate_hz": rate, "duration_s": 300}}
    )
    s = simulate(cfg, tmp_path, figures=False)
    assert s["stop_reason"] == "converged" and s["reached_target"]
    assert s["achieved_rate_hz"] == pytest.approx(rate)
    assert s["latency_median_s"] == pytest.approx(1.0 / rate)  # one sample of delay
    w = np.array(read_log(tmp_path / "log.csv")["w"], float)[-40:]
    signs = np.sign(w[np.abs(w) > 1e-6])
    assert np.sum(np.diff(signs) != 0) <= 6
