"""What every controller returns, and the interface the loop relies on."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from typing import Any, Generic, Protocol, TypeVar

from hbvs.core.measurement import Measurement


class Status(StrEnum):
    """Controller state after one update."""

    RUNNING = "running"
    """Moving towards the target."""
    HOLD = "hold"
    """Standing still this step (no usable measurement); the run goes on."""
    CONVERGED = "converged"
    """The stop rule fired: the outputs are at their goal. The run ends."""
    AT_TARGET = "at target"
    """Already at the target at the start: nothing to do. The run ends."""
    FAILED = "failed"
    """The controller cannot go on (e.g. undefined epipoles at the start). The run ends."""
    LOST = "lost"
    """The target was searched for within the search budget and not found. The run ends."""

    @property
    def terminal(self) -> bool:
        """Whether this status ends the run."""
        return self in (Status.CONVERGED, Status.AT_TARGET, Status.FAILED, Status.LOST)


@dataclass(frozen=True)
class Command:
    """Velocity command of one step.

    Attributes
    ----------
    v : float
        Linear velocity, m/s, positive forward along the optical axis.
    w : float
        Angular velocity, rad/s, positive counter-clockwise seen from above.
    status : Status
        What the controller is doing.
    message : str
        Human-readable detail, for HOLD, AT_TARGET, FAILED and CONVERGED.
    telemetry : Mapping[str, float]
        Controller-specific values for the log (references, errors, phase), keyed by the names
        in the controller's ``telemetry_fields``.
    """

    v: float
    w: float
    status: Status = Status.RUNNING
    message: str = ""
    telemetry: Mapping[str, float] = field(default_factory=dict)

    @classmethod
    def stop(cls, status: Status, message: str, **telemetry: float) -> Command:
        """A zero-velocity command with a status and a reason."""
        return cls(0.0, 0.0, status, message, telemetry)


#: A robot's wheel limit: ``(v, w)`` (m/s, rad/s) scaled so that no wheel exceeds its speed.
WheelLimit = Callable[[float, float], tuple[float, float]]

E = TypeVar("E", bound=Enum)


class CodeTable(Generic[E]):
    """A fixed number for each member of an enum, for the telemetry log (numbers only), and back.

    The numbers are written down, not taken from the members' order, so that adding or
    reordering a member cannot change what a log already written means.

    Parameters
    ----------
    codes : Mapping
        Every member of one enum, each with its own whole number.
    """

    def __init__(self, codes: Mapping[E, int]) -> None:
        members = set(type(next(iter(codes))))
        if set(codes) != members or len(set(codes.values())) != len(codes):
            raise ValueError("a code table gives every member of its enum a code of its own")
        self._codes = dict(codes)
        self._members = {code: member for member, code in codes.items()}

    def code(self, member: E) -> float:
        """The member's number, as the telemetry holds it."""
        return float(self._codes[member])

    def member(self, code: float | None) -> E | None:
        """The member a logged number stands for (``None``: missing, ``nan`` or unknown)."""
        if code is None or not math.isfinite(code) or code != int(code):
            return None
        return self._members.get(int(code))


class Controller(Protocol):
    """A controller maps measurements to commands; it keeps whatever state it needs."""

    name: str
    telemetry_fields: tuple[str, ...]

    def reset(self) -> None:
        """Forget all state: the next update starts a new run."""

    def update(self, measurement: Measurement) -> Command:
        """Command for the measurement of this step (``measurement.t`` is its time)."""
        ...

    def summary_state(self) -> dict[str, Any]:
        """What the run's summary should say of the controller (e.g. its case, its retries)."""
        ...
