"""The codes controllers log as numbers, as tables from name to number and back.

Telemetry columns are numbers (``log.csv``, Rerun); a phase or a search mode is logged as its
code in a :class:`~hbvs.control.base.CodeTable`. The tables live here, apart from the
controllers, so that whoever reads a log (the Rerun recorder, figures) decodes them without
importing a named controller.
"""

from __future__ import annotations

from enum import StrEnum

from hbvs.control.base import CodeTable


class Phase(StrEnum):
    """What the FOV homing controller is doing."""

    APPROACH = "approach"
    REVERSE = "reverse"
    SETTLE = "settle"
    TURN = "turn"
    DRIVE = "drive"
    DONE = "done"


#: The phase's number in the telemetry (``phase``).
PHASE_CODES: CodeTable[Phase] = CodeTable(
    {
        Phase.APPROACH: 0,
        Phase.REVERSE: 1,
        Phase.SETTLE: 2,
        Phase.TURN: 3,
        Phase.DRIVE: 4,
        Phase.DONE: 5,
    }
)
