"""The end of a homing run: stand still, average, and stop at the noise limit.

A fixed tolerance (say 5 mm and 0.2 deg) stops a robot that could still do better, or never stops
one whose estimate is noisier than the tolerance. The rule here decides from the estimate's own
uncertainty instead. At the target's depth the robot stands still for a few frames; the mean of
their pose estimates and its standard error say where it is and how well that is known. A
residual is worth correcting only when it is both statistically real (larger than
``confidence`` standard errors) and larger than what the wheels can resolve (an e-puck wheel
moves in whole motor steps of 0.13 mm, so a heading changes by at least one step over the axle,
about 0.14 deg, and a step fixes a residual only if it exceeds half a step). When no residual
is, moving can no longer improve the pose, and the run ends.

Corrections are the smallest moves that fix one residual. A unicycle cannot move sideways, so a
small lateral error is fixed by a **shift**: turn in place to ``-atan(x / b)``, back up ``b``
along that heading (which removes ``x``), turn back to zero, drive forward to the target's depth.
It steers on the heading only, which the estimate knows far better than the lateral position
away from the goal (there a small error in the wall's normal turns into millimetres of ``x``).
A large lateral error needs a reverse and a fresh approach. A depth or heading error needs a
**creep** along the axis: a turn in place to zero heading, then a straight drive of whole
control periods (drives are not steered: millimetre pose noise would only make the wheels
dither). Each correction is followed by another settle, and their number is bounded.

The package holds three pieces: :mod:`.rule` (the parameters, the settled estimate and the
verdict), :mod:`.moves` (the shift, the reverse and the creep, and the pacing of timed drives)
and :mod:`.machine` (the :class:`Endgame` that sequences them for the homing controller).
"""

from hbvs.control.endgame.machine import Endgame, Outcome, Step
from hbvs.control.endgame.moves import (
    Move,
    Pacing,
    Segment,
    creep_segments,
    reverse_distance,
    shift_plan,
    shift_segments,
    timed_drive,
    timed_move,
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

__all__ = [
    "Endgame",
    "EndgameParams",
    "Move",
    "Outcome",
    "Pacing",
    "Resolution",
    "Segment",
    "Settled",
    "Step",
    "Verdict",
    "creep_segments",
    "floors",
    "on_loop",
    "reverse_distance",
    "shift_plan",
    "shift_segments",
    "timed_drive",
    "timed_move",
    "timed_turn",
    "tolerances",
    "verdict",
]
