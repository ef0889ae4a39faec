"""Frames published against frames received: what a lossy camera transport looks like.

A ROS 2 camera publishing large images best effort (the sensor-data QoS) over UDP loses whole
frames: a 640x480 ``bgra8`` image (1.2 MB) travels as some twenty fragments, and one fragment
dropped by a full socket buffer drops the frame. The subscriber sees only gaps. Three signs
tell how many frames were published, each a lower bound:

- the middleware's *message lost* events (Fast DDS reports a best-effort sample it never
  completed): received + lost;
- the camera's ``camera_info``, small and published with every image under the same stamp:
  the number of them;
- the stamps of the received images (offline, a bag): the span over the camera's period.

:class:`FrameTally` keeps these events over a sliding window; :meth:`FrameTally.loss` says
when most frames are lost, and :func:`loss_message` what to do about it. :func:`stamp_gaps`
counts the frames missing from a recording by its stamps. Times are ``time.monotonic()``
seconds; stamps are the messages' header stamps in seconds.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

#: The window the loss is judged over, seconds.
WINDOW_S = 4.0
#: The loss is judged once this long has passed since the first frame event, seconds.
SETTLE_S = 2.0
#: ... and once at least this many frames were published in the window.
MIN_PUBLISHED = 8
#: More than this fraction of the published frames lost: the transport is the problem.
MAX_LOSS = 0.5
#: A camera publishing under this fraction of the loop's rate is reported as slower than it.
SLOW_FRACTION = 0.8
#: Images larger than this travel as several UDP fragments (Fast DDS's 64 kB datagrams), bytes.
FRAGMENT_BYTES = 64_000


@dataclass(frozen=True)
class FrameLoss:
    """Frames published and received on a topic over a window.

    Attributes
    ----------
    received : int
        Images that arrived.
    published : int
        Images published, as far as the signs tell (a lower bound).
    span_s : float
        The window, seconds.
    image_bytes : int
        The size of the last image received, bytes (0: none arrived).
    """

    received: int
    published: int
    span_s: float
    image_bytes: int

    @property
    def lost(self) -> int:
        """Images published that did not arrive."""
        return max(0, self.published - self.received)

    @property
    def fraction_lost(self) -> float:
        """The fraction of the published images that did not arrive (0 with none published)."""
        return self.lost / self.published if self.published else 0.0

    def as_dict(self) -> dict[str, float | int]:
        """The summary's fields."""
        return {
            "published": self.published,
            "received": self.received,
            "lost": self.lost,
            "fraction_lost": round(self.fraction_lost, 4),
            "window_s": round(self.span_s, 3),
        }


def loss_message(topic: str, loss: FrameLoss) -> str:
    """One line: how many frames arrived, why they are likely lost, and what to do.

    Parameters
    ----------
    topic : str
        The image topic.
    loss : FrameLoss
        What the tally saw.

    Returns
    -------
    str
        E.g. ``4 of 80 frames published on /image_raw in the last 8 s arrived (95% lost; ...)``.
    """
    pct = round(100 * loss.fraction_lost)
    head = (
        f"{loss.received} of {loss.published} frames published on {topic} in the last "
        f"{loss.span_s:.0f} s arrived ({pct}% lost"
    )
    if loss.image_bytes > FRAGMENT_BYTES:
        size = _size(loss.image_bytes)
        why = (
            f"; best-effort images of {size} travel as UDP fragments, and one lost fragment "
            "loses the frame)"
        )
    else:
        why = ")"
    remedy = (
        ": start both the camera and hbvs with FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA (Fast DDS; "
        "or shared memory), or subscribe to the compressed topic (--camera ros2:TOPIC/compressed), "
        "or publish smaller images, or raise the socket receive buffers (sysctl "
        "net.core.rmem_max); see docs/robot.md"
    )
    return head + why + remedy


def slow_camera_message(topic: str, camera_hz: float, loop_hz: float) -> str:
    """One line: the camera publishes slower than the loop runs, and what to do."""
    return (
        f"the camera on {topic} publishes {camera_hz:.2g} frames/s, slower than the loop's "
        f"{loop_hz:g} Hz: each step waits for a frame; lower --rate to {_floor_rate(camera_hz)} "
        "or raise the camera's frame rate"
    )


def _floor_rate(hz: float) -> str:
    return f"{max(math.floor(hz * 10) / 10, 0.1):g}"


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


class FrameTally:
    """The frame events of one image topic, over a sliding window.

    Parameters
    ----------
    topic : str
        The image topic, as the messages name it.
    window_s : float
        How far back :meth:`loss` and :meth:`rate_hz` look, seconds.
    """

    def __init__(self, topic: str, window_s: float = WINDOW_S) -> None:
        self.topic = topic
        self.window_s = window_s
        self._received: deque[float] = deque()
        self._lost: deque[tuple[float, int]] = deque()
        self._infos: deque[tuple[float, float]] = deque()
        self._info_stamps: set[float] = set()
        self.first_s: float | None = None
        self.image_bytes = 0
        #: Totals over the whole run.
        self.total_received = 0
        self.total_lost = 0
        self.total_infos = 0

    def _start(self, now: float) -> None:
        if self.first_s is None:
            self.first_s = now

    def image(self, now: float, nbytes: int) -> None:
        """An image arrived at ``now`` (``nbytes`` long)."""
        self._start(now)
        self._received.append(now)
        self.image_bytes = nbytes
        self.total_received += 1
        self._trim(now)

    def lost(self, now: float, count: int) -> None:
        """The middleware reports ``count`` images lost at ``now``."""
        if count <= 0:
            return
        self._start(now)
        self._lost.append((now, count))
        self.total_lost += count
        self._trim(now)

    def info(self, now: float, stamp: float) -> None:
        """A camera_info with header stamp ``stamp`` arrived at ``now`` (one per published
        image; a repeated stamp is counted once).
        """
        if stamp in self._info_stamps:
            return
        self._start(now)
        self._infos.append((now, stamp))
        self._info_stamps.add(stamp)
        self.total_infos += 1
        self._trim(now)

    def _trim(self, now: float) -> None:
        edge = now - self.window_s
        while self._received and self._received[0] < edge:
            self._received.popleft()
        while self._lost and self._lost[0][0] < edge:
            self._lost.popleft()
        while self._infos and self._infos[0][0] < edge:
            self._info_stamps.discard(self._infos.popleft()[1])

    def window(self, now: float) -> FrameLoss:
        """Published and received over the window ending at ``now``."""
        self._trim(now)
        received = len(self._received)
        by_events = received + sum(count for _, count in self._lost)
        published = max(received, by_events, len(self._infos))
        start = self.first_s if self.first_s is not None else now
        return FrameLoss(received, published, min(self.window_s, now - start), self.image_bytes)

    def loss(self, now: float) -> FrameLoss | None:
        """The window's loss when most frames are lost (judged once the window has settled),
        else ``None``.
        """
        if self.first_s is None or now - self.first_s < SETTLE_S:
            return None
        loss = self.window(now)
        if loss.published < MIN_PUBLISHED or loss.fraction_lost <= MAX_LOSS:
            return None
        return loss

    def rate_hz(self, now: float) -> float | None:
        """Images published per second over the window, once it has settled, else ``None``."""
        if self.first_s is None or now - self.first_s < SETTLE_S:
            return None
        loss = self.window(now)
        return loss.published / loss.span_s if loss.span_s > 0 else None

    def totals(self) -> dict[str, int]:
        """The run's totals: images received, reported lost, camera_infos seen."""
        published = max(self.total_received + self.total_lost, self.total_infos)
        return {
            "received": self.total_received,
            "published": published,
            "lost": max(0, published - self.total_received),
        }


#: The percentile of a recording's stamp intervals taken as the camera's period.
PERIOD_PERCENTILE = 20
#: A recording missing more than this fraction of its frames is reported.
MAX_MISSING = 0.1


def gap_message(topic: str, gaps: StampGaps) -> str | None:
    """One line when a recording misses more than :data:`MAX_MISSING` of its frames (how
    many, the longest gap, what to do), else ``None``.
    """
    if gaps.missing < 2 or gaps.missing <= MAX_MISSING * gaps.expected:
        return None
    return (
        f"the images on {topic} miss {gaps.missing} of about {gaps.expected} frames by their "
        f"stamps (a gap of up to {gaps.longest_gap_s:.2g} s): the recording lost frames on the "
        "way; record over FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA or the compressed topic "
        "(docs/robot.md)"
    )


@dataclass(frozen=True)
class StampGaps:
    """Frames missing from a recording, by its stamps.

    Attributes
    ----------
    frames : int
        Frames recorded.
    period_s : float
        The camera's period (:func:`stamp_gaps`), seconds (NaN: under two frames).
    expected : int
        Frames a camera at that period publishes over the recording's span.
    longest_gap_s : float
        The longest interval between consecutive stamps, seconds.
    """

    frames: int
    period_s: float
    expected: int
    longest_gap_s: float

    @property
    def missing(self) -> int:
        """Frames the stamps say are missing."""
        return max(0, self.expected - self.frames)

    def as_dict(self) -> dict[str, float | int]:
        """The summary's fields."""
        return {
            "frames": self.frames,
            "expected": self.expected,
            "missing": self.missing,
            "period_s": round(self.period_s, 6) if math.isfinite(self.period_s) else None,
            "longest_gap_s": round(self.longest_gap_s, 6),
        }


def stamp_gaps(stamps: np.ndarray | list[float]) -> StampGaps:
    """Count the frames missing from stamped frames (a bag's images, in recording order).

    The period is the median of the intervals between consecutive stamps (sorted; repeated
    stamps ignored) that lie within half of the 20th percentile of them: it stays the camera's
    while at least one interval in five is a single period (a third of the frames lost at
    random leaves about half), and jitter in the stamps does not shrink it. An interval of
    ``k`` periods (rounded) holds ``k - 1`` missing frames.

    Parameters
    ----------
    stamps : array_like
        Header stamps, seconds.

    Returns
    -------
    StampGaps
    """
    t = np.unique(np.asarray(stamps, dtype=float))
    t = t[np.isfinite(t)]
    if t.size < 2:
        return StampGaps(int(t.size), float("nan"), int(t.size), 0.0)
    intervals = np.diff(t)
    rough = float(np.percentile(intervals, PERIOD_PERCENTILE))
    single = intervals[(intervals > 0.5 * rough) & (intervals < 1.5 * rough)]
    period = float(np.median(single))
    expected = int(t.size + np.sum(np.maximum(np.rint(intervals / period) - 1, 0)))
    return StampGaps(int(t.size), period, expected, float(intervals.max()))
