"""The endgame's state: settle, decide, carry out one correction, settle again.

See :mod:`hbvs.control.endgame` for the idea, :mod:`.rule` for the decision and :mod:`.moves`
for the corrections.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from hbvs.control.endgame.moves import (
    Move,
    Pacing,
    Segment,
    creep_segments,
    reverse_distance,
    shift_segments,
    timed_drive,
    timed_turn,
)
from hbvs.control.endgame.rule import (
    EndgameParams,
    Resolution,
    Settled,
    Verdict,
    floors,
    on_loop,
    tolerances,
    verdict,
)
from hbvs.core.geometry import wrap_angle


class Outcome(StrEnum):
    """What the endgame hands back to the homing controller."""

    NONE = "none"
    """Keep going: the step's command is in the result."""
    DONE = "done"
    """At the noise limit (or out of corrections): stop."""
    APPROACH = "approach"
    """Too far short of the target's depth for a creep: approach again."""
    REVERSE = "reverse"
    """A lateral error too large for a shift, or past the target's depth by more than a creep:
    reverse ``back_m`` behind the target and approach again."""


@dataclass(frozen=True)
class Step:
    """One step of the endgame.

    Attributes
    ----------
    v, w : float
        Command, m/s and rad/s (zero unless ``outcome`` is ``NONE``).
    move : Move
        What it is doing.
    outcome : Outcome
        Whether the homing controller takes over again.
    back_m : float
        Reverse distance for ``Outcome.REVERSE``, metres.
    clean : bool
        For ``Outcome.DONE``: whether the noise limit was reached (not the correction budget).
    reached : bool
        For ``Outcome.DONE``: whether the settled pose is within the caps (``position_tol_m``,
        ``heading_tol_deg``); out of corrections beyond them, the run has failed.
    """

    v: float
    w: float
    move: Move
    outcome: Outcome = Outcome.NONE
    back_m: float = 0.0
    clean: bool = True
    reached: bool = True


class Endgame:
    """Stand still, average, decide; then settle again after each correction.

    Parameters
    ----------
    params : EndgameParams
        Frames, confidence, floors, correction moves.
    resolution : Resolution
        The wheels' smallest pose change.
    caps : tuple of float
        Largest distance (m) and heading error (rad) ever accepted.
    k_phi, w_max : float
        Heading gain (1/s) and turn-rate limit (rad/s) of the turns at full pace; the homing
        controller slows them down for the loop's dead time with :meth:`schedule`.
    """

    def __init__(
        self,
        params: EndgameParams,
        resolution: Resolution,
        caps: tuple[float, float],
        k_phi: float,
        w_max: float,
    ) -> None:
        self.params = params
        self.resolution = resolution
        self.caps = caps
        self._k_phi, self._w_max = k_phi, w_max  # at full pace
        #: How the loop paces the moves now (see :meth:`schedule`).
        self.pacing = Pacing(1.0, k_phi, w_max)
        self.corrections = 0
        self.settled: Settled | None = None
        #: Why the endgame stopped: at the noise limit, or where moving no longer helps.
        self.limit = "the noise limit"
        #: the settle before the last correction of each kind (what it set out to fix)
        self._before: dict[Verdict, Settled] = {}
        self.move = Move.SETTLE
        self._window: list[tuple[float, float, float]] = []
        self._skip = 0
        self._plan: list[Segment] = []
        self._speed = 0.0  # of the move under way: m/s or rad/s, signed
        self._left = 0.0  # of the move under way still to go: metres or radians, signed
        self._sent = 0.0  # the rate commanded at the last step, acting since ``_t_last``
        self._floor = 0.0  # the slowest rate the wheels make (a step a second)
        self._t_last = 0.0
        self._heading = 0.0  # where the plan's moves have turned the robot so far, radians
        self.active = False

    def schedule(self, pace: float, period_s: float, latency_s: float) -> None:
        """Pace the moves for the loop (the homing controller calls this every update).

        Parameters
        ----------
        pace : float
            Fraction of full speed the loop's dead time allows (1: full speed); it scales the
            turns' gain and rate limit and the drives' speed.
        period_s : float
            The loop's period, seconds (0: not known yet); timed drives last whole periods.
        latency_s : float
            Age of the measurements, seconds: a settle skips one more frame for each period
            beyond the first, since older images still show the robot moving.
        """
        lag = max(0, math.ceil(latency_s / period_s) - 1) if period_s > 0 else 0
        self.pacing = Pacing(pace, pace * self._k_phi, pace * self._w_max, period_s, lag)

    @property
    def moves_resolution(self) -> Resolution:
        """The smallest pose change a corrective move makes on this loop (:func:`.rule.on_loop`):
        a residual under half of it is not worth a move.
        """
        return on_loop(self.resolution, self.pacing.period_s)

    def start(self, moving: bool) -> None:
        """Begin a settle (skipping a few frames first if the robot was moving: more on a loop
        whose images are older than its period, see :meth:`schedule`).
        """
        self.active = True
        self.move = Move.SETTLE
        self._window = []
        self._skip = self.params.settle_skip + self.pacing.lag_frames if moving else 0

    def tolerances(self) -> tuple[float, float, float]:
        """The last settle's noise limit ``(x, z, phi)``, or the floors before any settle."""
        if self.settled is None:
            position, heading = floors(self.params, self.moves_resolution)
            return position, position, heading
        return tolerances(self.settled, self.params, self.moves_resolution)

    def step(self, t: float, x: float, z: float, phi: float) -> Step:
        """The endgame's command for one valid pose estimate (metres, radians)."""
        if self.move is Move.SETTLE:
            return self._settle(t, x, z, phi)
        segment = self._plan[0]
        # what the last command did: its rate for as long as it held (a late step counts
        # in full, so that a loop's jitter does not add up over a move)
        self._left -= self._sent * max(0.0, t - self._t_last)
        self._t_last = t
        if self._left * math.copysign(1.0, self._speed) <= 1e-12:
            return self._next(t, x, z, phi)
        rate = self._speed
        if self.pacing.period_s > 0.0:  # the last period covers just what is left
            last = max(abs(self._left) / self.pacing.period_s, self._floor)
            rate = math.copysign(min(abs(rate), last), rate)
        self._sent = rate
        if segment.kind is Move.TURN:
            return Step(0.0, rate, Move.TURN)
        # drive straight: steering on estimates noisier than the drive's own heading drift
        # would only dither
        return Step(rate, 0.0, Move.DRIVE)

    def _next(self, t: float, x: float, z: float, phi: float) -> Step:
        """Start the plan's next segment (its first command is this step's), or settle again."""
        self._plan.pop(0)
        if not self._plan:
            self.start(moving=True)
            return Step(0.0, 0.0, Move.SETTLE)
        self._begin(t)
        return self.step(t, x, z, phi)

    def _begin(self, t: float) -> None:
        """Start the plan's first segment at ``t``: a metered turn or drive.

        Its rate is the timed move's (:func:`.moves.timed_turn`, :func:`.moves.timed_drive`);
        :meth:`step` counts what each command did for as long as it held, and the move ends
        when the amount is covered. A turn goes from the heading the plan has reached (the
        settle's, then each turn's own) to the segment's; stepper wheels make it at a step a
        second at least.
        """
        seg = self._plan[0]
        self.move = seg.kind
        if seg.kind is Move.TURN:
            angle = float(wrap_angle(seg.heading - self._heading))
            self._heading = seg.heading
            floor = 2.0 * self.resolution.heading_rad  # a step of both wheels, opposite ways
            self._speed, _ = timed_turn(t, angle, self.params, self.pacing, floor)
            self._left = angle
        else:
            floor = self.resolution.position_m  # stepper wheels: a step a second at least
            self._speed, _ = timed_drive(t, seg.distance, self.params, self.pacing, floor)
            self._left = seg.distance
        self._floor = floor
        # a move of nothing (already there) ends at once
        self._sent, self._t_last = 0.0, t

    def _settle(self, t: float, x: float, z: float, phi: float) -> Step:
        eg = self.params
        if self._skip > 0:
            self._skip -= 1
        else:
            self._window.append((x, z, phi))
        if len(self._window) < eg.settle_frames:
            return Step(0.0, 0.0, Move.SETTLE)
        self.settled = settled = Settled.of(self._window)
        choice = verdict(settled, eg, self.moves_resolution)
        sx, sz, sphi = settled.mean
        beyond_caps = math.hypot(sx, sz) > self.caps[0] or abs(sphi) > self.caps[1]
        if choice is Verdict.DONE and beyond_caps:
            choice = Verdict.LATERAL if abs(sx) > abs(sz) else Verdict.CREEP
        self.limit = "the noise limit"
        if not beyond_caps and not self._improves(choice, settled):
            # the last move of this kind did not help: moving cannot; another residual may
            # still be worth its own move
            choice = self._other_than(choice, settled)
            self.limit = "the point where moving no longer improves the pose"
        if choice is not Verdict.DONE:
            self._before[choice] = settled  # what this correction sets out to fix
        if choice is Verdict.DONE or self.corrections >= eg.max_corrections:
            self.active = False
            clean = choice is Verdict.DONE
            return Step(0.0, 0.0, Move.SETTLE, Outcome.DONE, clean=clean, reached=not beyond_caps)
        self.corrections += 1
        if choice is Verdict.LATERAL and abs(sx) > eg.shift_max_m:
            self.active = False
            back = reverse_distance(sx, eg)
            return Step(0.0, 0.0, Move.SETTLE, Outcome.REVERSE, back_m=back)
        if abs(sz) > eg.creep_max_m:
            self.active = False
            if sz > 0.0:  # past the target's depth: an approach only drives forward
                back = reverse_distance(sx, eg)
                return Step(0.0, 0.0, Move.SETTLE, Outcome.REVERSE, back_m=back)
            return Step(0.0, 0.0, Move.SETTLE, Outcome.APPROACH)
        if choice is Verdict.LATERAL:
            # a shift ends on a drive that sets the depth afresh: a creep after it starts over
            self._before.pop(Verdict.CREEP, None)
            self._plan = shift_segments(sx, sz, eg)
        else:  # creep: heading, then depth
            self._plan = creep_segments(sz, turn_first=abs(sphi) > self.tolerances()[2])
        self._heading = sphi
        self._begin(t)
        return self.step(t, *settled.mean)  # the correction's first command is this step's

    def _other_than(self, choice: Verdict, settled: Settled) -> Verdict:
        """The correction still worth making once ``choice`` no longer helps."""
        if choice is not Verdict.LATERAL:
            return Verdict.DONE
        _, tol_z, tol_phi = tolerances(settled, self.params, self.moves_resolution)
        _, z, phi = settled.mean
        return Verdict.CREEP if abs(z) > tol_z or abs(phi) > tol_phi else Verdict.DONE

    def _improves(self, choice: Verdict, settled: Settled) -> bool:
        """Whether a correction of this kind is still worth making.

        Since the last correction of the same kind (other corrections may have come between),
        the residual it aimed at must have at least halved; if it has not, the robot's own
        precision (latency, wheel steps, slip, a bias of the estimate) is the limit, and moving
        again would only move it about.
        """
        if choice is Verdict.DONE or choice not in self._before:
            return True
        before, now = self._before[choice].mean, settled.mean
        if choice is Verdict.LATERAL:
            return abs(now[0]) <= 0.5 * abs(before[0])
        depth = abs(now[1]) <= 0.5 * abs(before[1])
        heading = abs(now[2]) <= 0.5 * abs(before[2])
        return depth or heading

    def describe(self) -> str:
        """Where the last settle put the robot, and the noise limit it was judged against."""
        if self.settled is None:
            return "no settled estimate"
        x, z, phi = self.settled.mean
        tol_x, tol_z, tol_phi = self.tolerances()
        return (
            f"x {x * 1000:+.2f} mm, z {z * 1000:+.2f} mm, phi {math.degrees(phi):+.3f} deg "
            f"(noise limit {tol_x * 1000:.2f} mm, {tol_z * 1000:.2f} mm, "
            f"{math.degrees(tol_phi):.3f} deg over {self.settled.frames} frames)"
        )
