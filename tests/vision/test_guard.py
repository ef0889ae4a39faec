"""The guard of the refinement: held-out tracks, the truncated residual, the paired test."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.core.geometry import transfer_points
from hbvs.vision.guard import HOLD_OUT_EVERY, judge_tracks, significant_gain


def _tracks(rng: np.random.Generator, n: int = 200) -> np.ndarray:
    return rng.uniform([20, 20], [300, 220], (n, 2))


def test_the_guard_keeps_a_residual_the_held_out_tracks_confirm(rng):
    src = _tracks(rng)
    shift = np.array([0.6, -0.3])
    dst = src + shift + rng.normal(0, 0.02, src.shape)  # every track moved alike
    R, verdict = judge_tracks(src, dst, 15)
    assert verdict.accepted and R is not None
    assert R[:2, 2] == pytest.approx(shift, abs=0.02)
    assert verdict.held_out == len(src) // HOLD_OUT_EVERY
    assert verdict.residual_after_px < 0.05 < 0.6 < verdict.residual_before_px


def test_the_guard_refuses_a_residual_the_held_out_tracks_contradict(rng):
    src = _tracks(rng)
    dst = src + rng.normal(0, 0.02, src.shape)
    fitted = np.arange(len(src)) % HOLD_OUT_EVERY != HOLD_OUT_EVERY - 1
    dst[fitted] += np.array([0.6, -0.3])  # the tracks it fits moved, the held-out ones did not
    R, verdict = judge_tracks(src, dst, 15)
    assert R is None and not verdict.accepted
    assert "held-out residual" in verdict.reason
    assert verdict.residual_after_px > verdict.residual_before_px


def test_without_the_guard_the_residual_of_all_tracks_is_kept(rng):
    # the tracks the guard refuses (the held-out ones contradict the rest): without it, nothing
    # is held out and the residual homography is fitted to all of them
    src = _tracks(rng)
    dst = src + rng.normal(0, 0.02, src.shape)
    fitted = np.arange(len(src)) % HOLD_OUT_EVERY != HOLD_OUT_EVERY - 1
    shift = np.array([0.6, -0.3])
    dst[fitted] += shift
    assert judge_tracks(src, dst, 15)[0] is None
    R, verdict = judge_tracks(src, dst, 15, guard=False)
    assert verdict.accepted and R is not None and verdict.held_out == 0
    moved = (transfer_points(R, src) - src).mean(axis=0)
    assert moved == pytest.approx(shift * fitted.mean(), abs=0.03)  # all tracks, alike
    assert judge_tracks(src[:10], dst[:10], 15, guard=False)[0] is None  # too few tracks


# ---- issue 22: the guard on real optics ----


def test_a_gain_within_the_noise_is_not_significant(rng):
    before = rng.uniform(0.0, 0.2, 40)
    after = before + rng.normal(0.0, 0.05, 40)
    after -= after.mean() - before.mean() + 0.002  # a tiny mean gain, far within the noise
    assert significant_gain(before, after, 0.0)
    assert not significant_gain(before, after, 2.0)
    assert significant_gain(before, before - 0.05 + rng.normal(0.0, 0.01, 40), 2.0)


def test_the_strict_guard_refuses_a_residual_within_the_tracks_noise(rng):
    # every track moved 0.03 px; the held-out ones carry 0.3 px of noise in opposite pairs, so
    # that their loss falls by exactly 0.03^2 on average: a gain, but far within their noise
    src = _tracks(rng)
    shift = np.array([0.03, 0.0])
    dst = src + shift
    held = np.flatnonzero(np.arange(len(src)) % HOLD_OUT_EVERY == HOLD_OUT_EVERY - 1)
    noise = rng.normal(0, 0.3, (len(held) // 2, 2))
    dst[held[: len(noise)]] += noise
    dst[held[len(noise) : 2 * len(noise)]] -= noise
    loose = judge_tracks(src, dst, 15)
    strict = judge_tracks(src, dst, 15, significance=2.0)
    assert loose[0] is not None and loose[1].residual_after_px < loose[1].residual_before_px
    assert strict[0] is None and "standard errors" in strict[1].reason
    clear = src + np.array([0.6, 0.0]) + rng.normal(0, 0.3, src.shape)
    assert judge_tracks(src, clear, 15, significance=2.0)[0] is not None
