"""The route study (``hbvs routes``): teach each shape, then repeat it under each fault with
hbvs and the baselines, on local cores or Dask; a table, a summary and figures.

The faults (:data:`~hbvs.sim.route_faults.ROUTE_FAULTS`) act between teaching and repeating.
Methods: ``hbvs`` and the baselines ``odometry`` and ``heading`` (:mod:`hbvs.route.baselines`).

Output folder: ``routes/SHAPE-sSEED/`` (the taught routes), ``repeats/NAME/`` (each repeat's
log), ``runs.csv`` (a row a repeat), ``summary.json``, ``route_SHAPE.png``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import SimConfig
from hbvs.core.errors import UsageError
from hbvs.core.tomlio import deep_merge
from hbvs.sim.route_faults import ROUTE_FAULTS, without_keys
from hbvs.studies.sweep_run import raise_if_interrupted

METHODS = ("hbvs", "odometry", "heading")

RUN_FIELDS = (
    "shape",
    "seed",
    "fidelity",
    "fault",
    "method",
    "completed",
    "stop_reason",
    "final_position_m",
    "final_heading_deg",
    "cross_track_rmse_m",
    "cross_track_max_m",
    "reached_m",
    "route_length_m",
    "teach_time_s",
    "repeat_time_s",
    "repeat_over_teach",
    "keys",
    "key_switches",
    "relocalisations",
    "wall_time_s",
)


@dataclass(frozen=True)
class TeachTask:
    """Teach one shape with one seed into ``folder``."""

    config: dict[str, Any]
    folder: str


@dataclass(frozen=True)
class RepeatTask:
    """Repeat a taught route under a fault with a method; the run folder is ``out``."""

    shape: str
    seed: int
    fault: str
    method: str
    config: dict[str, Any]
    route: str
    out: str


def parse_names(text: str, known: Sequence[str], what: str) -> list[str]:
    """Comma-separated names, each one of ``known`` (``all`` for every one).

    A name given twice counts once.

    Raises
    ------
    UsageError
        An unknown name, an empty one (two commas), or none (a command-line mistake: exit 2).
    """
    names = [n.strip() for n in text.split(",")]
    if names == ["all"]:
        return list(known)
    if "" in names and names != [""]:
        raise UsageError(
            f"{what}: an empty name in {text!r:.60}; give names separated by single commas"
        )
    names = [n for n in names if n]
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise UsageError(
            f"{what}: {', '.join(unknown) or 'none given'}; choose from {', '.join(known)}"
        )
    return list(dict.fromkeys(names))


def run_teach(task: TeachTask) -> dict[str, Any]:
    """Teach (in a worker); the row says the keys taken."""
    from hbvs.sim.routes import teach

    s = teach(SimConfig.model_validate(task.config), Path(task.folder), figures=False)
    raise_if_interrupted(s)
    return {"folder": task.folder, "converged": s.converged, "keys": s.state["keys"]}


def run_repeat(task: RepeatTask) -> dict[str, Any]:
    """Repeat (in a worker); its row of ``runs.csv``."""
    from hbvs.core.geometry import Pose
    from hbvs.sim.routes import repeat

    _, (ox, oz, ophi), _ = ROUTE_FAULTS[task.fault]
    config = SimConfig.model_validate(task.config)
    offset = Pose(ox, oz, math.radians(ophi))
    s = repeat(
        config,
        Path(task.route),
        Path(task.out),
        figures=False,
        start_offset=offset,
        method=task.method,
    )
    raise_if_interrupted(s)
    st, d = s.state, s.as_dict()
    route = json.loads((Path(task.route) / "route.json").read_text(encoding="utf-8"))
    return {
        "shape": task.shape,
        "seed": task.seed,
        "fidelity": config.fidelity,
        "fault": task.fault,
        "method": task.method,
        "completed": bool(d["reached_target"]),
        "stop_reason": str(s.stop_reason),
        "final_position_m": d["final_error"]["position_m"],
        "final_heading_deg": d["final_error"]["heading_deg"],
        "cross_track_rmse_m": st["cross_track_rmse_m"],
        "cross_track_max_m": st["cross_track_max_m"],
        "reached_m": st["reached_m"],
        "route_length_m": route["length_m"],
        "teach_time_s": route["teach_time_s"],
        "repeat_time_s": s.end_time_s,
        "repeat_over_teach": st["repeat_over_teach"],
        "keys": st["keys"],
        "key_switches": st.get("key_switches"),
        "relocalisations": st.get("relocalisations"),
        "wall_time_s": s.wall_time_s,
    }


def plan(
    base: dict[str, Any],
    out: Path,
    shapes: Sequence[str],
    seeds: int,
    faults: Sequence[str],
    methods: Sequence[str],
    first_seed: int = 0,
) -> tuple[list[TeachTask], Callable[[], list[RepeatTask]]]:
    """The teaching tasks, and a function that gives the repeat tasks once they are done
    (routes with deleted keys are copies of the taught ones). The routes of each shape are
    seeds ``first_seed`` to ``first_seed + seeds - 1``.
    """
    teach_tasks = []
    for shape in shapes:
        for seed in range(first_seed, first_seed + seeds):
            config = deep_merge(base, {"route": {"shape": shape}, "random_seed": seed})
            teach_tasks.append(TeachTask(config, str(out / "routes" / f"{shape}-s{seed}")))

    def repeats() -> list[RepeatTask]:
        tasks = []
        for t in teach_tasks:
            shape, seed = t.config["route"]["shape"], t.config["random_seed"]
            for fault in faults:
                overrides, _, deleted = ROUTE_FAULTS[fault]
                route = Path(t.folder)
                if deleted:
                    route = without_keys(route, route.with_name(f"{route.name}-{fault}"), deleted)
                config = deep_merge(t.config, overrides)
                for method in methods:
                    name = f"{shape}-s{seed}-{fault}-{method}"
                    tasks.append(
                        RepeatTask(
                            shape,
                            seed,
                            fault,
                            method,
                            config,
                            str(route),
                            str(out / "repeats" / name),
                        )
                    )
        return tasks

    return teach_tasks, repeats


def _median(values: Sequence[float]) -> float | None:
    good = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(good)) if good else None


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per fault and method: runs, completion, cross-track RMSE (median) and max (largest),
    final error (median), time against the teaching (median).
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["fault"], r["method"]), []).append(r)
    out = {}
    for (fault, method), rs in groups.items():
        maxes = [r["cross_track_max_m"] for r in rs if r["cross_track_max_m"] is not None]
        out[f"{fault}/{method}"] = {
            "fault": fault,
            "method": method,
            "runs": len(rs),
            "completed": sum(bool(r["completed"]) for r in rs) / len(rs),
            "cross_track_rmse_m_median": _median([r["cross_track_rmse_m"] for r in rs]),
            "cross_track_max_m": max(maxes) if maxes else None,
            "final_position_m_median": _median([r["final_position_m"] for r in rs]),
            "final_heading_deg_median": _median([r["final_heading_deg"] for r in rs]),
            "repeat_over_teach_median": _median([r["repeat_over_teach"] for r in rs]),
        }
    return out


def table(summary: dict[str, Any]) -> str:
    """The summary as a plain-text table, a row per fault and method."""
    head = (
        f"{'fault':10s} {'method':9s} {'runs':>4s} {'done':>5s} {'rmse mm':>8s} "
        f"{'max mm':>7s} {'final mm':>9s} {'final deg':>9s} {'x teach':>7s}"
    )

    def f(v: float | None, scale: float = 1.0, fmt: str = ".1f") -> str:
        return "-" if v is None else format(v * scale, fmt)

    lines = [head]
    for g in summary.values():
        lines.append(
            f"{g['fault']:10s} {g['method']:9s} {g['runs']:4d} {g['completed'] * 100:4.0f}% "
            f"{f(g['cross_track_rmse_m_median'], 1000):>8s} {f(g['cross_track_max_m'], 1000):>7s} "
            f"{f(g['final_position_m_median'], 1000, '.2f'):>9s} "
            f"{f(g['final_heading_deg_median'], 1, '.3f'):>9s} "
            f"{f(g['repeat_over_teach_median'], 1, '.2f'):>7s}"
        )
    return "\n".join(lines)


def run_study(
    base: dict[str, Any],
    out: Path,
    shapes: Sequence[str],
    seeds: int,
    faults: Sequence[str],
    methods: Sequence[str],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    figures: bool = True,
    first_seed: int = 0,
) -> dict[str, Any]:
    """Teach, then repeat; write ``runs.csv``, ``summary.json`` and the figures; returns the
    summary. Each shape gets ``seeds`` routes, seeds ``first_seed`` on (a held-out set: seeds
    no setting was tuned on).
    """
    from hbvs.runtime.shutdown import Signalled
    from hbvs.studies.sweep_run import SweepInterrupted, execute

    teach_tasks, repeats = plan(base, out, shapes, seeds, faults, methods, first_seed)
    try:
        taught = execute(teach_tasks, workers, scheduler, fn=run_teach)
    except SweepInterrupted as exc:  # the count of the study's runs, not of its teachings
        planned = len(teach_tasks) * len(faults) * len(methods)
        raise Signalled(
            exc.signum,
            f"{len(exc.rows)} of {len(teach_tasks)} routes taught, none of the {planned} "
            "repeats run",
        ) from None
    failed = [t["folder"] for t in taught if not t["converged"]]
    rows = execute(repeats(), workers, scheduler, fn=run_repeat)
    _write_runs(out / "runs.csv", rows)
    summary = {
        "study": {
            "shapes": list(shapes),
            "seeds": seeds,
            "first_seed": first_seed,
            "faults": list(faults),
            "methods": list(methods),
            "fidelity": base.get("fidelity", "image"),
            "teaching_not_finished": failed,
        },
        "groups": summarise(rows),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if figures:
        from hbvs.studies.routes_figures import route_figures

        arena = SimConfig.model_validate(base).route.arena
        route_figures(out, rows, arena, seed=first_seed)
    return summary


def _write_runs(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    import csv

    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=RUN_FIELDS)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: r.get(k) for k in RUN_FIELDS})
