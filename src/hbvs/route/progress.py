"""Where a repeat is along its route: the phase, the key ahead, the choice among look-alikes.

Shared by the route's sensor (which key to register each frame to) and the follower (which
moves it on).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from hbvs.control.base import CodeTable


class Phase(StrEnum):
    """What the follower is doing."""

    LOCALISE = "localise"
    FOLLOW = "follow"
    HOME = "home"


PHASE_CODES: CodeTable[Phase] = CodeTable({Phase.LOCALISE: 0, Phase.FOLLOW: 1, Phase.HOME: 2})


@dataclass
class RouteProgress:
    """Which key the sensor registers to, shared by the sensor and the follower.

    Attributes
    ----------
    phase : Phase
        Localising (register to every key), following or homing (to ``ahead``).
    ahead : int
        Position in ``route.keys`` of the key to register to.
    measured : int
        Position of the key the last measurement is of (the sensor sets it).
    prefer_s : float or None
        Where the robot was last known to be (m along the route) when it localises anew;
        ``None`` at the start.
    """

    phase: Phase = Phase.LOCALISE
    ahead: int = 0
    measured: int = 0
    prefer_s: float | None = None


def choose_key(
    candidates: list[tuple[int, int]],
    s_keys: list[float],
    prefer_s: float | None,
    share: float = 0.8,
) -> int:
    """The key to localise on among those that matched, ``(position, inliers)`` each.

    A place a route passes twice (a loop driven twice, the crossing of a figure eight) looks
    alike from both passes, so the best match alone cannot tell them apart. Among the keys with
    at least ``share`` of the best inlier count: at the start, the first along the route; when
    localising anew, the nearest to where the robot was last known to be.
    """
    if not candidates:
        raise ValueError("no candidates")
    best = max(n for _, n in candidates)
    good = [j for j, n in candidates if n >= share * best]
    if prefer_s is None:
        return min(good, key=lambda j: s_keys[j])
    return min(good, key=lambda j: abs(s_keys[j] - prefer_s))
