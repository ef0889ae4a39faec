"""The ``summary.json`` of a run: one builder for simulated and real runs."""

from __future__ import annotations

import math
from typing import Any

from hbvs.config import SimConfig
from hbvs.control.base import Controller
from hbvs.core.measurement import Measurement
from hbvs.runtime.loop import RunResult
from hbvs.runtime.shutdown import signal_name


def run_summary(
    result: RunResult,
    controller: Controller,
    config: SimConfig,
    wall_s: float,
    *,
    clock: str = "run",
) -> dict[str, Any]:
    """What every run's summary holds: how it ended, the controller's state, the timing.

    ``stop_reason`` and ``message`` say how the run ended, ``signal`` which stop signal ended it
    (``SIGINT``, ``SIGTERM``, ``SIGHUP``; ``null`` otherwise) and ``robot_stop`` how the final
    stop went (``confirmed``, ``sent``, ``not confirmed`` or ``failed: ...``), ``watchdog_stops``
    how often the watchdog stopped the robot during the run.

    Parameters
    ----------
    result : RunResult
        How the loop ended.
    controller : Controller
        The controller of the run (its :meth:`summary_state` is included).
    config : SimConfig
        The resolved configuration.
    wall_s : float
        Wall-clock duration of the loop, seconds.
    clock : {"run", "sim"}
        Names the end time ``run_time_s`` (real time) or ``sim_time_s`` (simulated time).
    """
    state = {"case": None, "reversals": None, **controller.summary_state()}
    summary = {
        "converged": result.stop_reason.reached,
        "stop_reason": result.stop_reason.value,
        "message": result.message,
        "signal": signal_name(result.signal) if result.signal is not None else None,
        "robot_stop": result.robot_stop,
        "watchdog_stops": result.watchdog_stops,
        "controller": config.controller.resolved,
        "case": state["case"],
        "iterations": result.iterations,
        f"{clock}_time_s": result.t_end_s,
        "rate_hz": config.loop.rate_hz,
        **(result.pace.summary() if result.pace is not None else {}),
        "reversals": state["reversals"],
        "wall_time_s": wall_s,
    }
    summary.update({k: v for k, v in state.items() if k not in summary})
    return summary


def estimated_pose(m: Measurement | None, d_hat_m: float) -> dict[str, float] | None:
    """The last pose estimate in metres (scaled by the controller's wall distance), if any."""
    if m is None or m.pose_scaled is None:
        return None
    ps = m.pose_scaled
    return {
        "x_m": ps.x_over_d * d_hat_m,
        "z_m": ps.z_over_d * d_hat_m,
        "phi_deg": math.degrees(ps.phi),
    }
