"""Search for the target when it is not in view, confirm it, then home: a controller wrapper.

Any homing controller works only while it sees the target. This wrapper adds what a robot put
down anywhere in a room needs:

- **wait**: a target that vanishes (an occluder, a dropped frame) is held for ``wait_s`` first;
  most losses are over by then.
- **search**: then the robot turns in place, towards the side where it last saw the target's
  centre (without a sighting, ``default_direction``: with an unknown room every direction is as
  short as the other, and one full turn sees everything), checking every frame.
- **confirm**: a frame with a homography that passes the estimator's checks stops the turn; the
  robot stands still until ``confirm_frames`` valid frames in a row agree on the pose (the
  first sighting of a run is confirmed so too). Another
  wall's texture can give a spurious homography in one frame, but not the same pose frame after
  frame, so it is never taken for the target.
- **home**: the homing controller starts afresh from the confirmed pose. A target lost again
  (the robot pushed or carried away) leads back to wait and search, not to the end of the run.

The run ends with ``Status.LOST`` (stop reason ``target lost``) only when the search budget is
spent: ``max_turns`` full turns or ``max_time_s`` seconds of one search.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Any, Literal

from pydantic import Field

from hbvs.control.base import CodeTable, Command, Controller, Status
from hbvs.core.geometry import ScaledPose, target_bearing
from hbvs.core.measurement import Measurement
from hbvs.core.params import Params


class SearchParams(Params):
    """Searching for the target when it is out of view (``[controller.search]``)."""

    enabled: bool = Field(True, description="search when the target is lost (fov_homing)")
    seed_too: bool = Field(
        False, description="also wrap the report's seed law (off: it stays faithful)"
    )
    wait_s: float = Field(
        1.0, ge=0, le=60, description="hold still this long before searching for a lost target"
    )
    start_wait_s: float = Field(
        0.3,
        ge=0,
        le=60,
        description="at the start, with nothing seen yet: hold still this long before searching",
    )
    rate_rad_s: float = Field(
        2.0,
        gt=0,
        le=10,
        description="turn rate of the search, at most a quarter of the field of view per dead "
        "time (latency plus period)",
    )
    default_direction: Literal["left", "right"] = Field(
        "left", description="which way to turn without a last sighting"
    )
    confirm_frames: int = Field(
        3, ge=1, le=100, description="valid frames in a row that must agree before homing"
    )
    confirm_distance: float = Field(
        0.03, gt=0, le=1, description="largest change of x/d and z/d between confirming frames"
    )
    confirm_heading_deg: float = Field(
        2.0, gt=0, le=90, description="largest heading change between confirming frames"
    )
    max_turns: float = Field(2.0, gt=0, le=100, description="full turns of one search")
    max_time_s: float = Field(60.0, gt=0, le=3600, description="duration of one search")

    def wraps(self, is_seed: bool) -> bool:
        """Whether a controller of this kind searches (the seed law only with ``seed_too``)."""
        return self.enabled and (not is_seed or self.seed_too)


class Mode(StrEnum):
    """What the search wrapper is doing."""

    HOMING = "homing"
    WAITING = "waiting"
    SEARCHING = "searching"
    CONFIRMING = "confirming"


#: The search mode's number in the telemetry (``search``).
MODE_CODES: CodeTable[Mode] = CodeTable(
    {Mode.HOMING: 0, Mode.WAITING: 1, Mode.SEARCHING: 2, Mode.CONFIRMING: 3}
)


class SearchingController:
    """A homing controller that searches for the target whenever it is out of view.

    Parameters
    ----------
    inner : Controller
        The homing controller (it sees only confirmed, valid measurements while homing).
    params : SearchParams
        Waiting, turning, confirming, budget.
    hfov : float, optional
        The camera's horizontal field of view, radians: on a slow loop the search turns no
        more than a quarter of it between a frame and the command it gives.
    """

    def __init__(self, inner: Controller, params: SearchParams, hfov: float | None = None) -> None:
        self.inner = inner
        self.params = params
        self.hfov = hfov
        self.name = inner.name
        self.telemetry_fields = (*inner.telemetry_fields, "search")
        self.reset()

    def reset(self) -> None:
        """Start a new run: nothing seen, nothing searched yet."""
        self.inner.reset()
        self.mode = Mode.WAITING
        self._acquired = False
        self.searches = 0
        self.search_time_s = 0.0
        self.turned_rad = 0.0  # over all searches
        self._lost_since: float | None = None
        self._began = 0.0
        self._turned = 0.0  # this search
        self._t_prev: float | None = None
        self._w = self._w_sent = 0.0
        self._dead = 0.0
        self._last_bearing: float | None = None
        self._confirm: list[ScaledPose] = []
        self._tries = 0

    def summary_state(self) -> dict[str, Any]:
        """The homing controller's state, and how much searching the run needed."""
        return {
            **self.inner.summary_state(),
            "searches": self.searches,
            "search_time_s": self.search_time_s,
            "search_turns": self.turned_rad / (2 * math.pi),
        }

    def update(self, measurement: Measurement) -> Command:
        """One step: home on a valid measurement, else wait, search and confirm."""
        m = measurement
        dt = 0.0 if self._t_prev is None else max(0.0, m.t - self._t_prev)
        self._t_prev = m.t
        self._dead = max(0.0, m.latency_s) + dt
        if self.mode in (Mode.SEARCHING, Mode.CONFIRMING):
            self._account(dt)
        seen = m.valid and m.pose_scaled is not None
        if self.mode is Mode.HOMING or self.mode is Mode.WAITING:
            if seen and not self._acquired:  # the first sighting is confirmed too
                self.mode, self._confirm, self._tries = Mode.CONFIRMING, [m.pose_scaled], 0
                if self.params.confirm_frames <= 1:
                    return self._resume(m)
                return self._still("target seen: confirming it")
            if seen:
                self.mode, self._lost_since = Mode.HOMING, None
                self._last_bearing = target_bearing(m.pose_scaled)
                return self._tag(self.inner.update(m))
            if self._lost_since is None:
                self._lost_since = m.t
            if m.t - self._lost_since < self._wait():
                self.mode = Mode.WAITING
                return self._tag(self.inner.update(m))
            self._start_search(m.t)
        if self.mode is Mode.CONFIRMING:
            if seen:
                self._tries += 1
                if self._agrees(m.pose_scaled):
                    self._confirm.append(m.pose_scaled)
                    if len(self._confirm) >= self.params.confirm_frames:
                        return self._resume(m)
                else:  # still turning (the command's delay) or a spurious fit: start over
                    self._confirm = [m.pose_scaled]
                if self._tries <= 2 * self.params.confirm_frames + 3:
                    return self._still("target seen: confirming it")
            self._confirm = []
            if self.searches == 0:  # not found yet at the start: wait, then search
                self.mode = Mode.WAITING
                self._lost_since = self._lost_since if self._lost_since is not None else m.t
                if m.t - self._lost_since < self._wait():
                    return self._tag(Command.stop(Status.HOLD, m.reason or "confirming"))
                self._start_search(m.t)
            self.mode = Mode.SEARCHING
        # searching
        if seen:
            self.mode, self._confirm, self._tries = Mode.CONFIRMING, [m.pose_scaled], 0
            if self.params.confirm_frames <= 1:
                return self._resume(m)
            return self._still("target seen: confirming it")
        return self._turn(m)

    # --- the pieces ---------------------------------------------------------------------------

    def _wait(self) -> float:
        """How long to hold still before a search (s): a target once seen may come back (an
        occluder, a dropped frame); at the start nothing has vanished, so the wait is short.
        """
        return self.params.wait_s if self._acquired else self.params.start_wait_s

    def _start_search(self, t: float) -> None:
        self.mode = Mode.SEARCHING
        self.searches += 1
        self._began, self._turned = t, 0.0
        if self._last_bearing is not None:
            # the target's centre was to the right (positive bearing): turn right (w < 0)
            side = -1.0 if self._last_bearing > 0 else 1.0
        else:
            side = 1.0 if self.params.default_direction == "left" else -1.0
        self._w = side * self.params.rate_rad_s

    def _account(self, dt: float) -> None:
        """Time and turn of the search so far (the turn as commanded)."""
        self.search_time_s += dt
        if self.mode is Mode.SEARCHING:
            self._turned += abs(self._w_sent) * dt
            self.turned_rad += abs(self._w_sent) * dt

    def _turn(self, m: Measurement) -> Command:
        p = self.params
        spent = m.t - self._began
        if self._turned >= p.max_turns * 2 * math.pi or spent >= p.max_time_s:
            turns = self._turned / (2 * math.pi)
            return self._tag(
                Command.stop(
                    Status.LOST,
                    f"target not found: searched {turns:.2f} turn(s) in {spent:.1f} s "
                    f"(budget {p.max_turns:g} turns, {p.max_time_s:g} s); last: {m.reason}",
                ),
            )
        w = self._w
        if self.hfov is not None and self._dead > 0:  # a slow loop: do not turn past the target
            w = math.copysign(min(abs(w), 0.25 * self.hfov / self._dead), w)
        self._w_sent = w
        return self._tag(Command(0.0, w, Status.RUNNING, "searching for the target"))

    def _agrees(self, pose: ScaledPose) -> bool:
        """Whether a pose agrees with the last confirming one (the robot stands still)."""
        last = self._confirm[-1]
        tol = self.params.confirm_distance
        return (
            abs(pose.x_over_d - last.x_over_d) <= tol
            and abs(pose.z_over_d - last.z_over_d) <= tol
            and abs(math.degrees(pose.phi - last.phi)) <= self.params.confirm_heading_deg
        )

    def _resume(self, m: Measurement) -> Command:
        """The target is confirmed: home afresh from here."""
        self.mode, self._confirm, self._lost_since = Mode.HOMING, [], None
        self._acquired = True
        self._last_bearing = target_bearing(m.pose_scaled)
        self.inner.reset()
        return self._tag(self.inner.update(m))

    def _still(self, message: str) -> Command:
        return self._tag(Command(0.0, 0.0, Status.RUNNING, message))

    def _tag(self, command: Command) -> Command:
        """The command with the wrapper's mode in the telemetry (:data:`MODE_CODES`)."""
        code = MODE_CODES.code(self.mode)
        return Command(
            command.v,
            command.w,
            command.status,
            command.message,
            {**command.telemetry, "search": code},
        )


def with_search(
    inner: Controller, params: SearchParams, is_seed: bool, hfov: float | None = None
) -> Controller:
    """``inner`` wrapped in a search, as the settings say (the seed law only if ``seed_too``)."""
    if not params.wraps(is_seed):
        return inner
    return SearchingController(inner, params, hfov)
