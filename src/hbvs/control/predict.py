"""Dead-time compensation: where the robot will be when the next command takes effect.

A measurement is ``latency_s`` old by the time the command computed from it reaches the wheels
(the image's age plus the command's delay). The commands sent in that time are known: the
controller sent them. Integrating the unicycle over them predicts the pose at the moment the new
command starts to act, so the law acts on the pose it will actually steer from (a Smith
predictor for a known dead time). What the prediction cannot know (slip, a wheel that lags its
command, timing jitter) stays as a smaller dead time, which the controller allows for in its
gains (``prediction_residual`` of :class:`~hbvs.control.fov_homing.FovHomingParams`).

Poses are in the target frame, metres and radians, and move as the unicycle (4.3) of
:func:`~hbvs.core.unicycle.integrate_unicycle`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle

#: One command as the wheels will carry it out: from ``start`` (s) on, ``v`` (m/s), ``w`` (rad/s).
Sent = tuple[float, float, float]


def predict(pose: Pose, t: float, until: float, sent: Sequence[Sent]) -> Pose:
    """The pose at ``until`` from the pose measured at ``t``, under the commands ``sent``.

    Parameters
    ----------
    pose : Pose
        The pose measured at time ``t``, metres and radians.
    t, until : float
        The measurement's time and the time to predict to, seconds (``until >= t``).
    sent : sequence of (start, v, w)
        The commands in the order sent, each acting from its ``start`` until the next one's
        (the last one until ``until``); before the first, the robot is taken to stand still.

    Returns
    -------
    Pose
        The predicted pose (heading wrapped).
    """
    for i, (start, v, w) in enumerate(sent):
        end = sent[i + 1][0] if i + 1 < len(sent) else until
        a, b = max(start, t), min(end, until)
        if b > a:
            pose = integrate_unicycle(pose, v, w, b - a)
    return pose


class CommandHistory:
    """The commands a controller sent lately, each with the time it takes effect.

    Parameters
    ----------
    horizon : int
        Commands kept (older ones cannot matter once the latency is shorter than this many
        periods).
    """

    def __init__(self, horizon: int = 64) -> None:
        self._sent: deque[Sent] = deque(maxlen=horizon)

    def clear(self) -> None:
        """Forget every command (a new run, or commands sent by someone else since)."""
        self._sent.clear()

    def record(self, start: float, v: float, w: float) -> None:
        """A command sent now that the wheels carry out from ``start`` (s) on."""
        while self._sent and self._sent[-1][0] >= start:
            self._sent.pop()  # a command that never took effect: superseded
        self._sent.append((start, v, w))

    def predict(self, pose: Pose, t: float, latency_s: float) -> Pose:
        """The pose measured at ``t`` carried ``latency_s`` ahead (no history: as measured)."""
        if not self._sent or latency_s <= 0.0:
            return pose
        # only the commands still acting after t: the newest few, found from the end
        first = len(self._sent) - 1
        while first > 0 and self._sent[first][0] > t:
            first -= 1
        return predict(pose, t, t + latency_s, list(self._sent)[first:])
