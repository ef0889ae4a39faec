"""Frames published against frames received (a lossy ROS 2 transport), and frames missing from
a recording by its stamps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.sources.frame_tally import (
    MIN_PUBLISHED,
    SETTLE_S,
    WINDOW_S,
    FrameTally,
    gap_message,
    loss_message,
    slow_camera_message,
    stamp_gaps,
)

BIG = 640 * 480 * 4  # a 640x480 bgra8 image, bytes


def camera(tally, seconds, hz=10.0, arrive=lambda k: True, lost_events=True, infos=True):
    """A camera publishing at ``hz`` for ``seconds`` from t = 100 s: the images that
    ``arrive(k)``, a lost event for each that does not, a camera_info for each; the end time."""
    n = round(seconds * hz)
    for k in range(n):
        t = 100.0 + k / hz
        if infos:
            tally.info(t, stamp=1000.0 + k / hz)
        if arrive(k):
            tally.image(t + 0.01, BIG)
        elif lost_events:
            tally.lost(t + 0.01, 1)
    return 100.0 + (n - 1) / hz + 0.02


def test_every_frame_arriving_is_no_loss_and_gives_the_camera_rate():
    tally = FrameTally("/img")
    end = camera(tally, 6.0)
    assert tally.loss(end) is None
    window = tally.window(end)
    assert window.received == window.published == 40 and window.fraction_lost == 0
    assert tally.rate_hz(end) == pytest.approx(10.0, rel=0.01)
    assert tally.totals() == {"received": 60, "published": 60, "lost": 0}


@pytest.mark.parametrize(
    ("lost_events", "infos"), [(True, True), (True, False), (False, True)], ids=str
)
def test_most_frames_lost_is_reported_from_lost_events_or_camera_infos(lost_events, infos):
    """4 of 80 frames arrive (the issue's Webots-shaped case): either sign alone tells."""
    tally = FrameTally("/img")
    end = camera(tally, 8.0, arrive=lambda k: k % 20 == 0, lost_events=lost_events, infos=infos)
    loss = tally.loss(end)
    assert loss is not None
    assert loss.received == 2 and loss.published == 40 and loss.span_s == WINDOW_S
    assert loss.fraction_lost == pytest.approx(0.95)
    assert tally.totals() == {"received": 4, "published": 80, "lost": 76}


def test_without_either_sign_nothing_is_known_lost():
    """A middleware without lost events and a camera without camera_info: no false alarm."""
    tally = FrameTally("/img")
    end = camera(tally, 8.0, arrive=lambda k: k % 20 == 0, lost_events=False, infos=False)
    assert tally.loss(end) is None and tally.window(end).lost == 0


def test_the_loss_is_judged_only_once_settled_and_on_enough_frames():
    tally = FrameTally("/img")
    end = camera(tally, SETTLE_S - 0.3, arrive=lambda k: False)  # all lost, but too soon
    assert tally.loss(end) is None
    tally = FrameTally("/img")
    end = camera(tally, 3.0, hz=(MIN_PUBLISHED - 1) / 4.0, arrive=lambda k: False)
    assert tally.window(end).published < MIN_PUBLISHED and tally.loss(end) is None


@pytest.mark.parametrize(("keep_every", "reported"), [(2, False), (3, True)])
def test_half_lost_is_tolerated_and_more_is_not(keep_every, reported):
    tally = FrameTally("/img")
    end = camera(tally, 6.0, arrive=lambda k: k % keep_every == 0)
    assert (tally.loss(end) is not None) is reported


def test_the_window_slides_a_transport_that_recovers_is_no_longer_lossy():
    tally = FrameTally("/img")
    camera(tally, 5.0, arrive=lambda k: False)
    for k in range(50):  # then 5 s of every frame
        t = 105.0 + k / 10
        tally.info(t, stamp=2000.0 + k / 10)
        tally.image(t + 0.01, BIG)
    assert tally.loss(110.0) is None
    assert tally.totals()["lost"] == 50


def test_a_repeated_camera_info_stamp_counts_once():
    tally = FrameTally("/img")
    for k in range(30):
        tally.info(100.0 + k / 10, stamp=5.0)  # a driver repeating one camera_info
    assert tally.window(103.0).published == 1


def test_the_loss_message_names_the_loss_the_cause_and_the_remedies():
    tally = FrameTally("/image_raw")
    end = camera(tally, 8.0, arrive=lambda k: k % 20 == 0)
    line = loss_message("/image_raw", tally.loss(end))
    assert line.startswith(
        "2 of 40 frames published on /image_raw in the last 4 s arrived (95% lost"
    )
    assert "images of 1.2 MB travel as UDP fragments" in line
    for remedy in ("FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA", "compressed", "smaller", "rmem_max"):
        assert remedy in line, remedy
    assert "\n" not in line
    small = FrameTally("/image_raw")
    for k in range(40):
        small.info(100.0 + k / 10, 1000.0 + k / 10)
    small.image(100.0, 160 * 120)
    assert "fragments" not in loss_message("/image_raw", small.window(104.0))


def test_a_slow_camera_message_suggests_a_rate_it_can_keep():
    line = slow_camera_message("/image_raw", 3.27, 10.0)
    assert "publishes 3.3 frames/s, slower than the loop's 10 Hz" in line
    assert "lower --rate to 3.2" in line


def test_stamp_gaps_count_the_frames_missing_between_stamps():
    stamps = [k / 10 for k in range(20) if k not in (3, 4, 11)]
    gaps = stamp_gaps(stamps)
    assert gaps.frames == 17 and gaps.expected == 20 and gaps.missing == 3
    assert gaps.period_s == pytest.approx(0.1) and gaps.longest_gap_s == pytest.approx(0.3)
    rng = np.random.default_rng(3)
    jittered = [k / 10 + rng.normal(0, 0.01) for k in range(50)]
    assert stamp_gaps(rng.permutation(jittered + jittered[:5])).missing == 0  # order, repeats
    one = stamp_gaps([1.0])
    assert one.missing == 0 and math.isnan(one.period_s) and one.as_dict()["period_s"] is None


def test_a_recording_missing_many_frames_is_reported_and_a_few_are_not():
    few = stamp_gaps([k / 10 for k in range(100) if k not in (10, 50)])
    assert few.missing == 2 and gap_message("/cam", few) is None
    many = stamp_gaps([k / 10 for k in range(100) if k % 4 != 1])
    line = gap_message("/cam", many)
    assert many.missing == 25 and line is not None
    assert "the images on /cam miss 25 of about 100 frames" in line and "LARGE_DATA" in line
