"""Many simulated runs: start poses over a workspace times noise seeds, for several controllers.

A run counts as a success when the robot ends within the success tolerance of the target, the
target's centre stayed in view at every step, and the run converged within its time limit.
Runs go to the local cores (a process pool) or to an existing Dask distributed cluster.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import SimConfig, deep_merge
from hbvs.errors import ConfigError
from hbvs.geometry import Pose, homography_from_pose, transfer_points


@dataclass(frozen=True)
class Workspace:
    """The region start poses are drawn from (metres, degrees)."""

    x_m: tuple[float, float] = (-0.25, 0.25)
    z_m: tuple[float, float] = (-0.80, -0.20)
    phi_deg: tuple[float, float] = (-30.0, 30.0)


@dataclass(frozen=True)
class Variant:
    """One controller setting to compare: a name and the configuration it changes."""

    name: str
    overrides: dict[str, Any]


def parse_variants(names: Sequence[str], epipoles: Sequence[str]) -> list[Variant]:
    """Controllers (``seed``, ``fov_homing``, ``improved``) times epipole sources for the seed.

    The seed needs epipoles, so it is run once per source (named ``seed:SOURCE``; the rig source
    puts the rig on the wall); the homography-only controller is run once.
    """
    out: list[Variant] = []
    for name in names:
        if name == "seed":
            for src in epipoles:
                over: dict[str, Any] = {"controller": {"name": "seed"}, "vision": {"epipoles": src}}
                if src == "rig":
                    over["scene"] = {"rig": True}
                out.append(Variant(f"seed:{src}", over))
        elif name in ("fov_homing", "improved"):
            out.append(Variant("fov_homing", {"controller": {"name": "fov_homing"}}))
        else:
            raise ConfigError(
                f"unknown controller {name!r}; choose from fov_homing, improved, seed"
            )
    return out


def central_half_in_view(config: SimConfig, pose: Pose) -> bool:
    """Whether the central half (in width and height) of the target image is in the view."""
    cam = config.camera.camera()
    wall = config.scene.wall()
    H = homography_from_pose(pose, cam.K, wall.distance_m, wall.normal)
    w, h = cam.width - 1, cam.height - 1
    quad = np.array(
        [[w / 4, h / 4], [3 * w / 4, h / 4], [3 * w / 4, 3 * h / 4], [w / 4, 3 * h / 4]]
    )
    hom = np.column_stack([quad, np.ones(4)]) @ H.T
    if np.any(hom[:, 2] <= 0):
        return False
    pix = transfer_points(H, quad)
    return bool(np.all((pix >= 0) & (pix <= [w, h])))


def sample_starts(
    config: SimConfig,
    workspace: Workspace,
    samples: int | None = None,
    grid: tuple[int, int, int] | None = None,
    seed: int = 0,
) -> list[Pose]:
    """Start poses in the workspace where the central half of the target image is in view.

    ``samples`` uniform draws (seeded by ``seed``), or an ``NX x NZ x NPHI`` grid.
    """
    if grid is not None:
        nx, nz, nphi = grid
        xs = np.linspace(*workspace.x_m, nx)
        zs = np.linspace(*workspace.z_m, nz)
        ps = np.linspace(*workspace.phi_deg, nphi)
        candidates = [Pose.from_degrees(x, z, p) for p in ps for z in zs for x in xs]
        return [c for c in candidates if central_half_in_view(config, c)]
    if samples is None:
        raise ConfigError("give --samples N or --grid NX,NZ,NPHI")
    rng = np.random.default_rng(seed)
    out: list[Pose] = []
    for _ in range(100 * samples):
        if len(out) == samples:
            break
        c = Pose.from_degrees(
            rng.uniform(*workspace.x_m),
            rng.uniform(*workspace.z_m),
            rng.uniform(*workspace.phi_deg),
        )
        if central_half_in_view(config, c):
            out.append(c)
    return out


@dataclass(frozen=True)
class Task:
    """One run of a sweep."""

    variant: str
    config: dict[str, Any]
    x_m: float
    z_m: float
    phi_deg: float
    seed: int


ROW_FIELDS = (
    "controller",
    "x_m",
    "z_m",
    "phi_deg",
    "seed",
    "success",
    "reached_target",
    "converged",
    "stop_reason",
    "final_position_m",
    "final_heading_deg",
    "time_s",
    "target_in_view",
    "steps_out_of_view",
    "target_lost",
    "reversals",
    "case",
    "wall_time_s",
)


def run_task(task: Task) -> dict[str, Any]:
    """Run one task (in a worker process or on a Dask worker); return its CSV row."""
    from hbvs.sim.run import simulate  # here, so that the module stays light to import

    config = SimConfig.model_validate(task.config)
    s = simulate(config, None, figures=False)
    e = s["final_error"]
    success = bool(s["reached_target"] and s["target_in_view"] and s["converged"])
    return {
        "controller": task.variant,
        "x_m": task.x_m,
        "z_m": task.z_m,
        "phi_deg": task.phi_deg,
        "seed": task.seed,
        "success": success,
        "reached_target": s["reached_target"],
        "converged": s["converged"],
        "stop_reason": s["stop_reason"],
        "final_position_m": e["position_m"],
        "final_heading_deg": e["heading_deg"],
        "time_s": s["sim_time_s"],
        "target_in_view": s["target_in_view"],
        "steps_out_of_view": s["steps_out_of_view"],
        "target_lost": s["stop_reason"] == "target lost" or not s["target_in_view"],
        "reversals": s["reversals"],
        "case": s["case"],
        "wall_time_s": s["wall_time_s"],
    }


def make_tasks(
    base: dict[str, Any], variants: Iterable[Variant], starts: Iterable[Pose], seeds: int
) -> list[Task]:
    """Every variant x start x seed, each with its own validated configuration."""
    tasks = []
    starts = list(starts)
    for v in variants:
        cfg = deep_merge(base, v.overrides)
        SimConfig.model_validate(cfg)  # fail early, in the caller, on a bad setting
        for p in starts:
            for k in range(seeds):
                over = {
                    "start": {"x_m": p.x, "z_m": p.z, "phi_deg": math.degrees(p.phi)},
                    "random_seed": k,
                }
                tasks.append(Task(v.name, deep_merge(cfg, over), p.x, p.z, math.degrees(p.phi), k))
    return tasks


def execute(
    tasks: Sequence[Task],
    workers: int | None = None,
    scheduler: str | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run tasks locally in ``workers`` processes (default: all cores) or on a Dask cluster.

    Results come back in task order; ``on_result`` sees each as it arrives.
    """
    if scheduler is not None:
        return _execute_dask(tasks, scheduler, on_result)
    n = workers or os.cpu_count() or 1
    if n == 1:
        rows = []
        for t in tasks:
            rows.append(run_task(t))
            if on_result:
                on_result(rows[-1])
        return rows
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=n) as pool:
        for row in pool.map(run_task, tasks, chunksize=max(1, len(tasks) // (8 * n))):
            rows.append(row)
            if on_result:
                on_result(row)
    return rows


def _execute_dask(
    tasks: Sequence[Task], address: str, on_result: Callable[[dict[str, Any]], None] | None
) -> list[dict[str, Any]]:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ConfigError("--scheduler needs Dask: pip install 'hbvs[cluster]'") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        futures = client.map(run_task, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        rows: list[dict[str, Any] | None] = [None] * len(futures)
        for fut in as_completed(futures):
            row = fut.result()
            rows[index[fut.key]] = row
            if on_result:
                on_result(row)
        return [r for r in rows if r is not None]
    finally:
        client.close()


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "p90": None}
    arr = np.asarray(values, dtype=float)
    return {"median": float(np.median(arr)), "p90": float(np.percentile(arr, 90))}


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per controller: runs, success rate, final errors and times (median, p90), target lost.

    Final errors are over all runs; times over the successful ones.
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
            "target_lost": sum(bool(r["target_lost"]) for r in rs),
        }
    return {"controllers": out}


def write_rows(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """The per-run CSV."""
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=ROW_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in ROW_FIELDS})


def table(summary: dict[str, Any]) -> str:
    """A plain-text comparison table."""
    head = (
        f"{'controller':22s} {'runs':>5s} {'success':>8s} {'pos med':>9s} {'pos p90':>9s} "
        f"{'head med':>9s} {'head p90':>9s} {'t med':>7s} {'t p90':>7s} {'lost':>5s}"
    )
    lines = [head, "-" * len(head)]

    def f(v: float | None, scale: float = 1.0, width: int = 9, digits: int = 2) -> str:
        return f"{v * scale:{width}.{digits}f}" if v is not None else f"{'-':>{width}}"

    for name, c in summary["controllers"].items():
        lines.append(
            f"{name:22s} {c['runs']:5d} {c['success_rate']:8.1%} "
            f"{f(c['final_position_m']['median'], 1000)} {f(c['final_position_m']['p90'], 1000)} "
            f"{f(c['final_heading_deg']['median'])} {f(c['final_heading_deg']['p90'])} "
            f"{f(c['time_s']['median'], 1, 7, 1)} {f(c['time_s']['p90'], 1, 7, 1)} "
            f"{c['target_lost']:5d}"
        )
    lines.append("(positions in mm, headings in deg, times in s over the successful runs)")
    return "\n".join(lines)


def convergence_maps(
    rows: Sequence[dict[str, Any]], out_dir: Path, n_slices: int = 3
) -> list[Path]:
    """For each controller, x-z maps per phi slice: marker by outcome, colour by final error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    phis = np.array([r["phi_deg"] for r in rows])
    edges = np.linspace(phis.min(), phis.max() + 1e-9, n_slices + 1)
    for name in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == name]
        fig, axes = plt.subplots(
            1, n_slices, figsize=(4.2 * n_slices, 4.4), sharey=True, squeeze=False
        )
        for i, ax in enumerate(axes[0]):
            sel = [r for r in rs if edges[i] <= r["phi_deg"] < edges[i + 1]]
            ok = [r for r in sel if r["success"]]
            bad = [r for r in sel if not r["success"]]
            if ok:
                sc = ax.scatter(
                    [r["x_m"] for r in ok],
                    [r["z_m"] for r in ok],
                    c=[min(r["final_position_m"] * 1000, 10.0) for r in ok],
                    cmap="viridis",
                    vmin=0,
                    vmax=10,
                    marker="o",
                    s=28,
                    label="success",
                )
                fig.colorbar(sc, ax=ax, label="final error (mm)")
            for failed, marker, colour, label in (
                (False, "x", "tab:red", "missed target"),
                (True, "^", "tab:orange", "target lost"),
            ):
                pts = [r for r in bad if bool(r["target_lost"]) is failed]
                if pts:
                    ax.scatter(
                        [r["x_m"] for r in pts],
                        [r["z_m"] for r in pts],
                        marker=marker,
                        c=colour,
                        s=36,
                        label=label,
                    )
            ax.plot(0, 0, "k*", ms=12)
            ax.set_title(f"{name}: phi in [{edges[i]:.0f}, {edges[i + 1]:.0f}) deg")
            ax.set_xlabel("x (m)")
            ax.grid(alpha=0.3)
            ax.set_aspect("equal", adjustable="datalim")
        axes[0][0].set_ylabel("z (m)")
        axes[0][0].legend(loc="lower left", fontsize=8)
        fig.tight_layout()
        path = Path(out_dir) / f"map_{name.replace(':', '_')}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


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
