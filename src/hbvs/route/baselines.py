"""The baselines a repeat is measured against, in the same runs and the same table.

- ``odometry``: replay the taught drive by odometry alone: the taught speed and curvature at
  each distance driven, no image. Exact on perfect wheels; it drifts with every slip.
- ``heading``: the principle of BearNav (Krajnik et al.): the same replay, plus a heading
  correction from the horizontal offset of the key image in the current view (the key taken
  nearest the distance driven). It corrects heading only; the lateral error is bounded only
  loosely, through the heading.

Both end when the odometry has covered the taught length (no homing at the last key).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hbvs.control.base import Command, Status
from hbvs.core.measurement import Measurement
from hbvs.route.folder import Route
from hbvs.route.geometry import path_lengths
from hbvs.route.progress import Phase, RouteProgress

#: The baselines by name.
BASELINES = ("odometry", "heading")


def taught_profile(route: Route) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The taught drive as arc length (m), speed (m/s) and curvature (1/m) at each step."""
    path = route.path
    s = path_lengths(path[:, :2])
    steps = max(1, len(path) - 1)
    dt = route.teach_time_s / steps if route.teach_time_s > 0 else 0.1
    ds = np.diff(s)
    dphi = np.diff(path[:, 2])
    v = np.concatenate([ds / dt, [0.0]])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(ds > 1e-9, dphi / np.maximum(ds, 1e-9), 0.0)
    return s, v, np.concatenate([kappa, [0.0]])


class TaughtReplay:
    """Replays the taught drive by distance driven; with ``heading_gain > 0``, corrected by
    the key image's horizontal offset (the ``heading`` baseline).

    Parameters
    ----------
    route : Route
        The taught route.
    progress : RouteProgress
        Shared with the sensor: the key nearest the distance driven.
    alpha_x : float
        The camera's horizontal focal length, pixels.
    heading_gain : float
        Turn rate per radian of offset, 1/s (0: the ``odometry`` baseline).
    min_speed_m_s : float
        The replay never drives slower than this while the route lasts (the taught drive's
        first and last steps stand still).
    """

    telemetry_fields = ("s_m", "offset_deg", "key")

    def __init__(
        self,
        route: Route,
        progress: RouteProgress,
        alpha_x: float,
        heading_gain: float = 0.0,
        min_speed_m_s: float = 0.01,
    ) -> None:
        self.route = route
        self.progress = progress
        self.alpha_x = alpha_x
        self.heading_gain = heading_gain
        self.min_speed = min_speed_m_s
        self.name = "heading" if heading_gain > 0 else "odometry"
        self.s_path, self.v_path, self.kappa = taught_profile(route)
        self.reset()

    def reset(self) -> None:
        """Back at the start of the route."""
        self.s = 0.0
        self.last_t: float | None = None
        self.last_v = 0.0
        self.corrections = 0
        self.progress.phase = Phase.FOLLOW
        self.progress.ahead = min(1, len(self.route.keys) - 1)

    def update(self, measurement: Measurement) -> Command:
        """The taught command at the distance driven, corrected by the key's offset."""
        m = measurement
        if self.last_t is not None:
            self.s += abs(self.last_v) * max(0.0, m.t - self.last_t)
        self.last_t = m.t
        length = float(self.s_path[-1])
        if self.s >= length - 1e-3:
            self.last_v = 0.0
            return Command.stop(Status.CONVERGED, "replayed the whole route", s_m=self.s)
        keys = self.route.keys
        # the key taken nearest the distance driven: its view is the one this place should have
        ahead = min(range(len(keys)), key=lambda j: abs(keys[j].s_m - self.s))
        self.progress.ahead = ahead
        v = max(float(np.interp(self.s, self.s_path, self.v_path)), self.min_speed)
        w = v * float(np.interp(self.s, self.s_path, self.kappa))
        offset = math.nan
        if self.heading_gain > 0 and m.valid and m.H is not None and abs(m.H[2, 2]) > 1e-9:
            # where the key's centre appears in this image: right of centre means the camera
            # has turned left of the key's heading
            offset = math.atan2(m.H[0, 2] / m.H[2, 2], self.alpha_x)
            w -= self.heading_gain * offset
            self.corrections += 1
        self.last_v = v
        telemetry = {"s_m": self.s, "offset_deg": math.degrees(offset), "key": float(ahead)}
        return Command(v, w, Status.RUNNING, "", telemetry)

    def summary_state(self) -> dict[str, Any]:
        """Distance replayed and corrections made."""
        return {"replayed_m": self.s, "corrections": self.corrections, "method": self.name}
