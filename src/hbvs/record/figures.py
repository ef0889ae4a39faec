"""Figures of a run, drawn from its folder (``log.csv`` and ``config.toml``).

- ``outputs.png``: h13 and h33 against their references (the report's Figure 5.1);
- ``commands.png``: v and w (Figure 5.2);
- ``epipoles.png``: e_CX and e_TX (Figure 7.3);
- ``path.png``: the path seen from above, with start, target and wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hbvs.config import SimConfig, resolve_config
from hbvs.core.errors import InputError
from hbvs.record.outputs import replace_link
from hbvs.record.runlog import load_log

#: The most log rows a figure is drawn from: a longer log is thinned evenly (every k-th row,
#: and the last), so that memory and time stay bounded; a figure has fewer pixels than that.
MAX_PLOT_ROWS = 20_000


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        return math.nan
    return value if math.isfinite(value) else math.nan


def _column(log: dict[str, list[str]], name: str) -> np.ndarray:
    """A log column as floats, ``nan`` where empty, absent, not a number or not finite."""
    values = log.get(name)
    if values is None:
        return np.full(len(log["step"]), np.nan)
    return np.array([_number(v) for v in values], dtype=float)


def _finish(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(replace_link(path), dpi=110)
    plt.close(fig)
    return path


def plot_outputs(log: dict[str, list[str]], path: Path) -> Path:
    """h13 and h33 with their references against time."""
    t = _column(log, "t_s")
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax, name, unit in ((axes[0], "h13", " (px)"), (axes[1], "h33", "")):
        ax.plot(t, _column(log, name), label=name, lw=1.6)
        ref = _column(log, f"{name}_ref")
        if np.isfinite(ref).any():
            ax.plot(t, ref, "--", label=f"{name} reference", lw=1.2)
        ax.set_ylabel(name + unit)
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    axes[0].set_title("Homography outputs and their references")
    axes[1].set_xlabel("time (s)")
    return _finish(fig, path)


def plot_commands(log: dict[str, list[str]], path: Path) -> Path:
    """Linear and angular velocity sent to the wheels against time."""
    t = _column(log, "t_s")
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    axes[0].step(t, _column(log, "v"), where="post", lw=1.4)
    axes[0].set_ylabel("v (m/s)")
    axes[1].step(t, _column(log, "w"), where="post", lw=1.4, color="tab:orange")
    axes[1].set_ylabel("w (rad/s)")
    axes[1].set_xlabel("time (s)")
    axes[0].set_title("Control output (plant input)")
    for ax in axes:
        ax.grid(alpha=0.3)
    return _finish(fig, path)


def plot_epipoles(log: dict[str, list[str]], path: Path) -> Path:
    """Horizontal coordinates of the current and target epipoles against time."""
    t = _column(log, "t_s")
    e_cx, e_tx = _column(log, "e_cx"), _column(log, "e_tx")
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.plot(t, e_cx, label="e_CX (current)", lw=1.4)
    ax.plot(t, e_tx, label="e_TX (target)", lw=1.4)
    finite = np.concatenate([e_cx[np.isfinite(e_cx)], e_tx[np.isfinite(e_tx)]])
    if finite.size and np.abs(finite).max() > 5000:
        ax.set_yscale("symlog", linthresh=100)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("epipole x (centred px)")
    ax.set_title("Epipole x-coordinates (undefined where the two camera centres meet)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    return _finish(fig, path)


def _heading_arrow(ax: plt.Axes, x: float, z: float, phi: float, size: float, **kw) -> None:
    ax.annotate(
        "",
        xy=(x - size * math.sin(phi), z + size * math.cos(phi)),
        xytext=(x, z),
        arrowprops={"arrowstyle": "->", "lw": 1.8, **kw},
    )


def plot_path(log: dict[str, list[str]], config: SimConfig, path: Path) -> Path:
    """The true path seen from above (x to the right, z forward), with start, target and wall."""
    x, z, phi = _column(log, "x_m"), _column(log, "z_m"), np.radians(_column(log, "phi_deg"))
    d = config.scene.wall_distance_m
    tilt = math.radians(config.scene.wall_tilt_deg)
    width = config.scene.wall_width_m
    hfov = math.radians(config.camera.hfov_deg)
    n = np.array([math.sin(tilt), math.cos(tilt)])
    centre = np.array([0.0, d / n[1]])
    along = np.array([n[1], -n[0]])
    ends = np.array([centre - 0.5 * width * along, centre + 0.5 * width * along])
    fig, ax = plt.subplots(figsize=(6, 6.5))
    ax.plot(ends[:, 0], ends[:, 1], color="0.3", lw=5, solid_capstyle="butt", label="wall")
    ax.plot(x, z, color="tab:blue", lw=1.8, label="path")
    size = 0.06 * max(1.0, d)
    if np.isfinite(x).any():
        i0 = int(np.flatnonzero(np.isfinite(x))[0])
        i1 = int(np.flatnonzero(np.isfinite(x))[-1])
        ax.plot(x[i0], z[i0], "o", color="tab:green", ms=8, label="start")
        _heading_arrow(ax, x[i0], z[i0], phi[i0], size, color="tab:green")
        for side in (-1, 1):  # field of view at the start
            a = phi[i0] + side * hfov / 2
            ax.plot(
                [x[i0], x[i0] - 0.5 * d * math.sin(a)],
                [z[i0], z[i0] + 0.5 * d * math.cos(a)],
                ":",
                color="tab:green",
                lw=1,
            )
        ax.plot(x[i1], z[i1], "s", color="tab:red", ms=6, label="end")
        _heading_arrow(ax, x[i1], z[i1], phi[i1], size, color="tab:red")
    ax.plot(0, 0, "*", color="k", ms=14, label="target")
    _heading_arrow(ax, 0.0, 0.0, 0.0, size, color="k")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("Path seen from above")
    return _finish(fig, path)


@dataclass(frozen=True)
class Figures:
    """The figures drawn from a run folder, and the damaged log rows left out.

    Attributes
    ----------
    paths : list[pathlib.Path]
        The files written.
    skipped : list[tuple[int, str]]
        ``(line, why)`` of each row of ``log.csv`` left out.
    """

    paths: list[Path]
    skipped: list[tuple[int, str]] = field(default_factory=list)


def draw_figures(run_dir: Path) -> Figures:
    """Draw every figure of a run folder into it from the log's valid rows.

    Raises
    ------
    InputError
        No ``log.csv``, or no valid step in it.
    ConfigError
        The folder's ``config.toml`` is not a valid configuration.
    """
    run_dir = Path(run_dir)
    log_path = run_dir / "log.csv"
    if not log_path.is_file():
        raise InputError(f"no log.csv in {run_dir}: is it a run folder?")
    rows = load_log(log_path, max_rows=MAX_PLOT_ROWS)
    log = rows.columns
    if not log.get("step"):
        n = len(rows.skipped)
        damaged = f" ({n} damaged row{'s' if n != 1 else ''} left out)" if n else ""
        raise InputError(f"{log_path} has no steps to plot{damaged}")
    config_path = run_dir / "config.toml"
    config = resolve_config(config_path if config_path.is_file() else None)
    paths = [
        plot_outputs(log, run_dir / "outputs.png"),
        plot_commands(log, run_dir / "commands.png"),
        plot_epipoles(log, run_dir / "epipoles.png"),
        plot_path(log, config, run_dir / "path.png"),
    ]
    return Figures(paths, rows.skipped)


def make_figures(run_dir: Path) -> list[Path]:
    """Draw every figure of a run folder into it; returns the files written."""
    return draw_figures(run_dir).paths


def describe_skipped(skipped: list[tuple[int, str]], limit: int = 3) -> str:
    """One line saying which log rows were left out, e.g. for ``hbvs plot``."""
    shown = "; ".join(f"line {n}: {why}" for n, why in skipped[:limit])
    more = f"; and {len(skipped) - limit} more" if len(skipped) > limit else ""
    noun = "row" if len(skipped) == 1 else "rows"
    return f"left out {len(skipped)} damaged {noun} of log.csv ({shown}{more})"
