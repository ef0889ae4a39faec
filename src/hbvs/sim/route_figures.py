"""Figures of routes: the arena from above with the taught path, its keys and repeated paths,
and the cross-track error along the route.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hbvs.config.route import ArenaConfig
from hbvs.record.outputs import replace_link
from hbvs.record.runlog import read_log
from hbvs.route.geometry import track

#: Line styles by method: hbvs solid, the baselines dashed and dotted.
STYLES = {"hbvs": "-", "odometry": "--", "heading": ":"}


def logged_path(log_path: Path) -> np.ndarray | None:
    """The true positions a run log holds (``x_m``, ``z_m``), N x 2 metres, or ``None``."""
    if not log_path.is_file():
        return None
    log = read_log(log_path)
    try:
        xz = [(float(x), float(z)) for x, z in zip(log["x_m"], log["z_m"], strict=True)]
    except (KeyError, ValueError):
        return None
    return np.array(xz) if xz else None


def route_figure(
    path: Path,
    arena: ArenaConfig | None,
    taught: np.ndarray,
    keys: np.ndarray,
    runs: Sequence[tuple[str, np.ndarray, str, str | None]],
    title: str,
) -> Path:
    """Draw the arena (unless ``None``: a route taught off the simulator), the taught path and
    its keys, and each run ``(label, xz, style, colour)`` from above, beside each run's
    cross-track error along the taught path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, along) = plt.subplots(1, 2, figsize=(12, 5))
    if arena is not None:
        W, F, B = arena.half_width_m, arena.front_m, arena.back_m
        top.plot([-W, W, W, -W, -W], [F, F, -B, -B, F], color="0.3", lw=3, label="walls")
    top.plot(taught[:, 0], taught[:, 1], color="black", lw=4, alpha=0.25, label="taught")
    top.plot(keys[:, 0], keys[:, 1], "k.", ms=7, label="keys")
    for label, xz, style, colour in runs:
        top.plot(xz[:, 0], xz[:, 1], style, color=colour, lw=1.2, label=label)
        s, cross = track(taught, xz)
        along.plot(s, cross * 1000, style, color=colour, lw=1.2, label=label)
    top.set_aspect("equal")
    top.set_xlabel("x (m, arena frame)" if arena is not None else "x (m, route frame)")
    top.set_ylabel("z (m)")
    top.set_title(title)
    top.legend(fontsize=6, loc="best")
    along.axhline(0, color="black", lw=0.5)
    along.set_xlabel("along the taught path (m)")
    along.set_ylabel("cross-track error (mm, + left of the way)")
    along.set_title("cross-track error against the taught path")
    if runs:
        along.legend(fontsize=6, loc="best")
    fig.tight_layout()
    fig.savefig(replace_link(path), dpi=110)
    plt.close(fig)
    return path
