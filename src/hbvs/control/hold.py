"""What the classic laws share: a pose scaled by ``d_hat``, predicted over the dead time, and a
stop once the estimate has stayed within tolerances for a few frames in a row.

The laws of :mod:`hbvs.control.polar` and :mod:`hbvs.control.nmpc` have no stop rule of their
own (their papers end at convergence); this one is ours, simpler than ``fov_homing``'s endgame
(no settle, no noise limit): the estimate's bias and noise stay in their final error.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import Field

from hbvs.control.base import Command, Status, WheelLimit
from hbvs.control.predict import CommandHistory
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.core.params import Params


class HeldLawParams(Params):
    """The pose's scale, its prediction, and the stop (keys shared by ``polar`` and ``nmpc``)."""

    wall_distance_estimate_m: float = Field(
        0.5, ge=0.01, le=100, description="d_hat: scales the estimated pose into metres"
    )
    predict: bool = Field(True, description="act on the pose predicted over the dead time")
    position_tol_m: float = Field(0.001, gt=0, le=1, description="stop within this distance")
    heading_tol_deg: float = Field(0.1, gt=0, le=90, description="... and this heading error")
    hold_frames: int = Field(3, ge=1, le=100, description="frames in a row inside both")


class Hold:
    """Counts the frames in a row whose pose is within the tolerances; ends the run at enough.

    Parameters
    ----------
    params : HeldLawParams
        The tolerances and the number of frames.
    """

    def __init__(self, params: HeldLawParams) -> None:
        self.params = params
        self.inside = 0
        self.final: Command | None = None

    def reset(self) -> None:
        """A new run: nothing held yet."""
        self.inside = 0
        self.final = None

    def near(self, pose: Pose) -> bool:
        """Whether the pose (metres) is within ``position_tol_m`` of the goal."""
        return math.hypot(pose.x, pose.z) <= self.params.position_tol_m

    def update(self, pose: Pose, **telemetry: float) -> Command | None:
        """Count one pose; the command that ends the run once enough frames were inside."""
        p = self.params
        inside = self.near(pose) and abs(math.degrees(pose.phi)) <= p.heading_tol_deg
        self.inside = self.inside + 1 if inside else 0
        if self.inside < p.hold_frames:
            return None
        message = f"within {p.position_tol_m * 1000:g} mm and {p.heading_tol_deg:g} deg"
        self.final = Command.stop(Status.CONVERGED, message, **telemetry)
        return self.final


class HeldLaw:
    """The frame of a classic law: the estimated pose in metres, predicted over the dead time
    from the commands sent, the stop of :class:`Hold`; subclasses give :meth:`law`.

    Parameters
    ----------
    params : HeldLawParams
        The scale, the prediction and the stop (and the subclass's own settings).
    limit : callable, optional
        The wheels' limit ``(v, w) -> (v, w)``, for the subclass to scale its commands to, so
        that the prediction integrates what the wheels do.
    """

    name = "held law"
    telemetry_fields: tuple[str, ...] = ()

    def __init__(self, params: HeldLawParams, limit: WheelLimit | None = None) -> None:
        self.params = params
        self.limit = limit
        self.history = CommandHistory()
        self.hold = Hold(params)

    def reset(self) -> None:
        """Forget the run."""
        self.history.clear()
        self.hold.reset()

    def summary_state(self) -> dict[str, Any]:
        """Nothing beyond the run's own summary: no phases, no retries."""
        return {}

    def update(self, measurement: Measurement) -> Command:
        """One step: hold on an invalid frame, else the law on the (predicted) pose."""
        m = measurement
        if self.hold.final is not None:
            return self.hold.final
        if not m.valid or m.pose_scaled is None:
            command = Command.stop(Status.HOLD, m.reason or "no pose estimate")
        else:
            pose = m.pose_scaled.in_metres(self.params.wall_distance_estimate_m)
            if self.params.predict:
                pose = self.history.predict(pose, m.t, m.latency_s)
            command = self.law(pose)
        self.history.record(m.t + max(0.0, m.latency_s), command.v, command.w)
        return command

    def law(self, pose: Pose) -> Command:
        """The command for a pose in metres (the subclass's law)."""
        raise NotImplementedError
