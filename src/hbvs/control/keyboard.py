"""Driving by hand from the keyboard, as a controller: each key sets the command it names,
held until the next key (a terminal tells when a key is pressed, not when it is let go).

Keys: ``w`` forward, ``x`` back, ``a`` / ``d`` forward and to the left / right, ``j`` / ``l``
turn on the spot to the left / right, ``s`` or space stop, ``+`` / ``-`` faster / slower
(a quarter each, between a tenth and twice the base speed), ``q`` end (the run ends
``converged``: the drive is done). Anything else is ignored.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from hbvs.control.base import Command, Status
from hbvs.core.measurement import Measurement

#: What each key asks for: (forward, turn) as multiples of the speed and of the turn rate.
KEYS: dict[str, tuple[float, float]] = {
    "w": (1.0, 0.0),
    "x": (-1.0, 0.0),
    "a": (1.0, 1.0),
    "d": (1.0, -1.0),
    "j": (0.0, 1.0),
    "l": (0.0, -1.0),
    "s": (0.0, 0.0),
    " ": (0.0, 0.0),
}
HELP = (
    "keys: w forward, x back, a/d forward left/right, j/l turn left/right on the spot, "
    "s or space stop, +/- faster/slower, q done"
)


class KeyboardDriver:
    """The command the last key named (see the module docstring).

    Parameters
    ----------
    read_keys : callable
        ``read_keys() -> str``: the keys pressed since the last call (empty for none).
    speed_m_s : float
        The base forward speed, m/s.
    turn_rate_rad_s : float
        The base turn rate, rad/s (``a``/``d`` arc at half of it).
    """

    name = "keyboard"
    telemetry_fields = ("key_v", "key_w")

    def __init__(
        self, read_keys: Callable[[], str], speed_m_s: float, turn_rate_rad_s: float
    ) -> None:
        self.read_keys = read_keys
        self.base = (speed_m_s, turn_rate_rad_s)
        self.reset()

    def reset(self) -> None:
        """Standing still, at the base speed."""
        self.factor = (0.0, 0.0)
        self.scale = 1.0
        self.keys = 0
        self.done = False

    def update(self, measurement: Measurement) -> Command:
        """The command of the last key pressed (``q``: the drive is over)."""
        for key in self.read_keys().lower():
            self.keys += 1
            if key == "q":
                self.done = True
            elif key == "+":
                self.scale = min(2.0, self.scale * 1.25)
            elif key == "-":
                self.scale = max(0.1, self.scale / 1.25)
            elif key in KEYS:
                self.factor = KEYS[key]
        if self.done:
            return Command.stop(Status.CONVERGED, "the drive is over (q)")
        fv, fw = self.factor
        v = fv * self.base[0] * self.scale
        w = fw * self.base[1] * self.scale * (0.5 if fv else 1.0)
        # standing still is part of driving by hand: running, so that no loss timer ends it
        message = "" if (v or w) else "standing: press a key"
        return Command(v, w, Status.RUNNING, message, {"key_v": v, "key_w": w})

    def summary_state(self) -> dict[str, Any]:
        """How many keys were pressed."""
        return {"keys_pressed": self.keys}
