"""What a sweep leaves: per-run rows, a summary per controller, a table and convergence maps."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.record.outputs import replace_link
from hbvs.studies.rows import CANNOT_START, RUN_ERROR, write_rows


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "p90": None}
    arr = np.asarray(values, dtype=float)
    return {"median": float(np.median(arr)), "p90": float(np.percentile(arr, 90))}


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per controller: runs, success rate, final errors, times and their ratio to the wheel
    limit, path and turning (median, p90), target lost.

    Final errors are over all runs; times, ratios, paths and turning over the successful ones.
    """
    out: dict[str, Any] = {}
    for name in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == name]
        ok = [r for r in rs if r["success"]]
        out[name] = {
            "runs": len(rs),
            "success_rate": len(ok) / len(rs),
            "final_position_m": _stats([r["final_position_m"] for r in rs]),
            "final_heading_deg": _stats([r["final_heading_deg"] for r in rs]),
            "time_s": _stats([r["time_s"] for r in ok]),
            "limit_s": _stats(_present(ok, "limit_s")),
            "time_ratio": _stats(_present(ok, "time_ratio")),
            "path_m": _stats(_present(ok, "path_m")),
            "turn_rad": _stats(_present(ok, "turn_rad")),
            "steps_out_of_view": _stats(_present(rs, "steps_out_of_view")),
            "target_lost": sum(bool(r["target_lost"]) for r in rs),
            "could_not_start": sum(r.get("stop_reason") == CANNOT_START for r in rs),
            "errors": sum(r.get("stop_reason") == RUN_ERROR for r in rs),
            "searched": sum(_searched(r) for r in rs),
            "search_time_s": _stats([float(r["search_time_s"]) for r in rs if _searched(r)]),
        }
    return {"controllers": out}


def _present(rows: Sequence[dict[str, Any]], key: str) -> list[float]:
    """The rows' values of ``key`` where there is one (older sweeps and failed rows have none)."""
    values = (r.get(key) for r in rows)
    return [float(v) for v in values if v is not None and v != ""]


def _searched(row: dict[str, Any]) -> bool:
    """Whether a run needed to search for the target (rows of older sweeps never did)."""
    return bool(int(row.get("searches") or 0))


def table(summary: dict[str, Any]) -> str:
    """A plain-text comparison table."""
    head = (
        f"{'controller':22s} {'runs':>5s} {'success':>8s} {'pos med':>9s} {'pos p90':>9s} "
        f"{'head med':>9s} {'head p90':>9s} {'t med':>7s} {'t p90':>7s} {'t/lim':>6s} "
        f"{'p90':>6s} {'path':>6s} {'lost':>5s} {'searched':>8s}"
    )
    lines = [head, "-" * len(head)]

    def f(v: float | None, scale: float = 1.0, width: int = 9, digits: int = 2) -> str:
        return f"{v * scale:{width}.{digits}f}" if v is not None else f"{'-':>{width}}"

    for name, c in summary["controllers"].items():
        lines.append(
            f"{name:22s} {c['runs']:5d} {c['success_rate']:8.1%} "
            f"{f(c['final_position_m']['median'], 1000)} {f(c['final_position_m']['p90'], 1000)} "
            f"{f(c['final_heading_deg']['median'], digits=3)} "
            f"{f(c['final_heading_deg']['p90'], digits=3)} "
            f"{f(c['time_s']['median'], 1, 7, 1)} {f(c['time_s']['p90'], 1, 7, 1)} "
            f"{f(_get(c, 'time_ratio', 'median'), 1, 6, 2)} "
            f"{f(_get(c, 'time_ratio', 'p90'), 1, 6, 2)} {f(_get(c, 'path_m', 'median'), 1, 6, 2)} "
            f"{c['target_lost']:5d} {c.get('searched', 0):8d}"
        )
    lines.append(
        "(positions in mm, headings in deg, times in s, t/lim: time over the wheel limit's, "
        "path: median m driven; times, ratios and paths over the successful runs)"
    )
    return "\n".join(lines)


def _get(c: dict[str, Any], key: str, stat: str) -> float | None:
    """A statistic of a summary's controller, ``None`` where an older summary lacks it."""
    value = c.get(key)
    return None if value is None else value[stat]


def convergence_maps(
    rows: Sequence[dict[str, Any]], out_dir: Path, n_slices: int | None = None
) -> list[Path]:
    """For each controller, x-z maps per phi slice: marker by outcome, colour by final error.

    Circles: homed with the target in view all along; squares: homed after searching for it;
    crosses: missed the target; triangles: lost it. Headings spanning more than half a turn
    are cut into four slices, else three. No rows, no maps.
    """
    if not rows:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    phis = np.array([r["phi_deg"] for r in rows])
    full_turn = phis.max() - phis.min() > 180
    if n_slices is None:
        n_slices = 4 if full_turn else 3
    if full_turn:  # quarter turns facing the target, the right wall, the back, the left wall
        edges = np.linspace(-180.0, 180.0, n_slices + 1) + 180.0 / n_slices
    else:
        edges = np.linspace(phis.min(), phis.max() + 1e-9, n_slices + 1)

    def phis_of(rs: Sequence[dict[str, Any]]) -> np.ndarray:
        a = np.array([r["phi_deg"] for r in rs], dtype=float)
        return (a - edges[0]) % 360.0 + edges[0] if full_turn else a

    ok_mm = [r["final_position_m"] * 1000 for r in rows if r["success"]]
    vmax = max(1.0, float(np.percentile(ok_mm, 98))) if ok_mm else 10.0
    for name in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == name]
        fig, axes = plt.subplots(
            1, n_slices + 1, figsize=(4.2 * (n_slices + 1), 4.4), sharey=True, squeeze=False
        )
        _draw_ratio(fig, axes[0][-1], rs, name)
        for i, ax in enumerate(axes[0][:-1]):
            sel = [r for r, a in zip(rs, phis_of(rs), strict=True) if edges[i] <= a < edges[i + 1]]
            _draw_slice(fig, ax, sel, vmax)
            ax.plot(0, 0, "k*", ms=12)
            ax.set_title(f"{name}: phi in [{edges[i]:.0f}, {edges[i + 1]:.0f}) deg")
            ax.set_xlabel("x (m)")
            ax.grid(alpha=0.3)
            ax.set_aspect("equal", adjustable="datalim")
        axes[0][0].set_ylabel("z (m)")
        legend: dict[str, Any] = {}
        for ax in axes[0][:-1]:
            for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
                legend.setdefault(label, handle)
        if legend:
            axes[0][0].legend(legend.values(), legend.keys(), loc="lower left", fontsize=8)
        fig.tight_layout()
        path = Path(out_dir) / f"map_{name.replace(':', '_')}.png"
        fig.savefig(replace_link(path), dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


def _draw_ratio(fig: Any, ax: Any, rows: Sequence[dict[str, Any]], name: str) -> None:
    """The map's last panel: each homed start, all headings, coloured by its time over the
    wheel limit's (failed starts in grey).
    """
    timed = [r for r in rows if r["success"] and r.get("time_ratio") not in (None, "")]
    if timed:
        ratios = [float(r["time_ratio"]) for r in timed]
        dots = ax.scatter(
            [r["x_m"] for r in timed],
            [r["z_m"] for r in timed],
            c=ratios,
            cmap="magma_r",
            vmin=1.0,
            vmax=max(3.0, float(np.percentile(ratios, 98))),
            s=28,
        )
        fig.colorbar(dots, ax=ax, label="time / wheel limit")
    bad = [r for r in rows if not r["success"]]
    if bad:
        ax.scatter([r["x_m"] for r in bad], [r["z_m"] for r in bad], c="0.6", marker="x", s=30)
    ax.plot(0, 0, "k*", ms=12)
    ax.set_title(f"{name}: time over the limit, all headings")
    ax.set_xlabel("x (m)")
    ax.grid(alpha=0.3)
    ax.set_aspect("equal", adjustable="datalim")


def _draw_slice(fig: Any, ax: Any, sel: Sequence[dict[str, Any]], vmax: float) -> None:
    """One phi slice of a convergence map."""
    bad = [r for r in sel if not r["success"]]
    colour_bar = None
    for searched, marker, label in ((False, "o", "homed"), (True, "s", "homed after a search")):
        ok = [r for r in sel if r["success"] and _searched(r) is searched]
        if ok:
            colour_bar = ax.scatter(
                [r["x_m"] for r in ok],
                [r["z_m"] for r in ok],
                c=[min(r["final_position_m"] * 1000, vmax) for r in ok],
                cmap="viridis",
                vmin=0,
                vmax=vmax,
                marker=marker,
                s=28,
                label=label,
            )
    if colour_bar is not None:
        fig.colorbar(colour_bar, ax=ax, label="final error (mm)")
    for kind, marker, colour, label in (
        ("missed", "x", "tab:red", "missed target"),
        ("lost", "^", "tab:orange", "target lost"),
        ("never", "s", "tab:gray", "could not start"),
    ):
        pts = [r for r in bad if _failure(r) == kind]
        if pts:
            ax.scatter(
                [r["x_m"] for r in pts],
                [r["z_m"] for r in pts],
                marker=marker,
                c=colour,
                s=36,
                label=label,
            )


def _failure(row: dict[str, Any]) -> str:
    """How a run failed: it never started (or raised), lost the target, or missed it."""
    if row.get("stop_reason") in (CANNOT_START, RUN_ERROR):
        return "never"
    return "lost" if bool(row["target_lost"]) else "missed"


def write_outputs(
    out_dir: Path, rows: Sequence[dict[str, Any]], meta: dict[str, Any]
) -> dict[str, Any]:
    """runs.csv, summary.json and the maps in ``out_dir``; returns the summary."""
    out_dir = Path(out_dir)
    write_rows(out_dir / "runs.csv", rows)
    summary = summarise(rows)
    summary["sweep"] = meta
    summary["maps"] = [p.name for p in convergence_maps(rows, out_dir)]
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary
