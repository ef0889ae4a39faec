"""``hbvs sweep``: many simulated runs over a workspace of starts, for several controllers."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from hbvs.cli.args import model_number, path_arg, positive, world_options, world_overrides
from hbvs.config.model import SimConfig
from hbvs.config.sections import LoopConfig

#: Most random starts, grid points along one axis, noise seeds, and local worker processes.
MAX_SAMPLES, MAX_GRID_SIDE, MAX_SEEDS, MAX_WORKERS = 100_000, 100, 100, 256
#: Most runs in one sweep (starts x seeds x controller variants).
MAX_RUNS = 1_000_000
#: The controllers and the seed's epipole sources a sweep can compare.
CONTROLLERS = ("fov_homing", "improved", "seed", "polar", "polar_true", "nmpc")
EPIPOLE_SOURCES = ("homography", "fundamental", "rig")


def parse_grid(text: str) -> tuple[int, int, int]:
    """``"NX,NZ,NPHI"`` -> three counts, each 1 to :data:`MAX_GRID_SIDE`."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or min(values) < 1 or max(values) > MAX_GRID_SIDE:
        raise argparse.ArgumentTypeError(
            f"--grid needs NX,NZ,NPHI (three counts, each 1 to {MAX_GRID_SIDE}), got {text!r:.40}"
        )
    return values  # type: ignore[return-value]


def parse_range(flag: str, lo_most: float, hi_most: float) -> Any:
    """An argparse type: ``LO,HI`` with ``lo_most <= LO < HI <= hi_most``."""

    def convert(text: str) -> tuple[float, float]:
        try:
            lo, hi = (float(v) for v in text.split(","))
        except ValueError:
            lo = hi = math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and lo_most <= lo < hi <= hi_most):
            raise argparse.ArgumentTypeError(
                f"{flag} needs LO,HI with {lo_most:g} <= LO < HI <= {hi_most:g}, got {text!r:.40}"
            )
        return lo, hi

    return convert


def address(text: str) -> str:
    """An argparse type: a scheduler address that is not empty."""
    if not text.strip() or "\0" in text or len(text) > 1000:
        raise argparse.ArgumentTypeError(
            f"expected an address such as tcp://host:8786, got {text!r:.40}"
        )
    return text.strip()


def name_list(choices: tuple[str, ...], what: str) -> Any:
    """An argparse type: a comma-separated list of names, each one of ``choices``."""

    def convert(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",")]
        if "" in names:
            raise argparse.ArgumentTypeError(
                f"an empty {what} name in {text!r:.60}: give names separated by single commas, "
                f"from {', '.join(choices)}"
            )
        bad = [n for n in names if n not in choices]
        if bad:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {bad[0]!r:.40}; choose from {', '.join(choices)} (comma-separated)"
            )
        return list(dict.fromkeys(names))

    return convert


def add_parser(sub: Any) -> None:
    """Register ``sweep`` and its options."""
    sw = sub.add_parser(
        "sweep",
        help="many runs over a workspace of start poses: success rates and convergence maps",
        description="Run controllers from many start poses times noise seeds. Workspace "
        "'view' (default): x in [-0.25, 0.25] m, z in [-0.80, -0.20] m, phi in [-30, 30] deg, "
        "where the central half of the target image is in view. Workspace 'room': x in "
        "[-0.5, 0.5] m, z in [-1.0, -0.15] m, any heading, in a room around the target (the "
        "controller searches). --x, --z, --phi set any box. Writes runs.csv, summary.json and "
        "maps; prints a table.",
    )
    sw.add_argument(
        "--workspace",
        choices=["view", "room"],
        default="view",
        help="starts with the target in view (default), or anywhere in the room",
    )
    sw.add_argument("--x", type=parse_range("--x", -20, 20), metavar="LO,HI", help="x range, m")
    sw.add_argument("--z", type=parse_range("--z", -50, 20), metavar="LO,HI", help="z range, m")
    sw.add_argument(
        "--phi", type=parse_range("--phi", -360, 360), metavar="LO,HI", help="heading range, deg"
    )
    sw.add_argument(
        "--controllers",
        type=name_list(CONTROLLERS, "controller"),
        default=["fov_homing", "seed"],
        help="comma-separated names (default fov_homing,seed)",
    )
    sw.add_argument(
        "--epipoles",
        type=name_list(EPIPOLE_SOURCES, "epipole source"),
        default=["homography"],
        help="epipole sources for the seed, comma-separated (default homography)",
    )
    sw.add_argument("--fidelity", choices=["model", "points", "image"], default="points")
    world_options(sw)
    starts = sw.add_mutually_exclusive_group()
    starts.add_argument(
        "--samples", type=positive(int, most=MAX_SAMPLES), metavar="N", help="random starts"
    )
    starts.add_argument(
        "--grid", type=parse_grid, metavar="NX,NZ,NPHI", help="a grid of starts (or --samples)"
    )
    sw.add_argument(
        "--seeds", type=positive(int, most=MAX_SEEDS), default=1, metavar="K", help="noise seeds"
    )
    sw.add_argument(
        "--seed",
        type=model_number(SimConfig, "random_seed"),
        default=0,
        help="seed of the start draw",
    )
    sw.add_argument(
        "--duration", type=model_number(LoopConfig, "duration_s"), default=120.0, metavar="SECONDS"
    )
    sw.add_argument(
        "--workers",
        type=positive(int, most=MAX_WORKERS),
        help="local processes (default: all cores)",
    )
    sw.add_argument(
        "--scheduler",
        type=address,
        metavar="ADDRESS",
        help="a Dask scheduler, e.g. tcp://host:8786",
    )
    sw.add_argument("--config", type=path_arg, help="TOML file for everything else")
    sw.add_argument("--out", type=path_arg, help="output folder (default runs/sweep-DATE-TIME)")
    sw.add_argument(
        "--overwrite",
        action="store_true",
        help="reuse an --out folder that holds files: take its lock (refused while another run "
        "holds it) and replace the sweep's own files there (runs.csv, summary.json, maps); "
        "other files are left alone",
    )
    sw.add_argument("--json", action="store_true", help="print summary.json")
    sw.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs sweep``."""
    from tqdm import tqdm

    from hbvs.cli.configs import resolve_flags
    from hbvs.core.errors import ConfigError
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.sim.build import check_engine
    from hbvs.studies.sweep import Workspace, plan_sweep, run_sweep
    from hbvs.studies.sweep_report import table

    over: dict[str, Any] = {"fidelity": args.fidelity, "loop": {"duration_s": args.duration}}
    workspace = Workspace.room() if args.workspace == "room" else Workspace()
    workspace = workspace.with_box(args.x, args.z, args.phi)
    if args.workspace == "room":
        over["scene"] = {"room": {"enabled": True}}
    over.update(world_overrides(args))
    config = resolve_flags(args.config, over)  # validated once here
    check_engine(config)
    variants = sum(len(args.epipoles) if c == "seed" else 1 for c in args.controllers)
    starts = args.samples if args.grid is None else args.grid[0] * args.grid[1] * args.grid[2]
    if starts is not None and starts * args.seeds * variants > MAX_RUNS:
        raise ConfigError(
            f"this sweep would be up to {starts * args.seeds * variants:,} runs, more than "
            f"{MAX_RUNS:,}: fewer starts, seeds or controllers"
        )
    tasks = plan_sweep(
        config,
        args.controllers,
        args.epipoles,
        samples=args.samples,
        workspace=workspace,
        grid=args.grid,
        seeds=args.seeds,
        seed=args.seed,
    )
    run_dir = claim_run_dir(args.out, "sweep", args.overwrite, inputs=[args.config])
    out = run_dir.path
    bar = tqdm(total=len(tasks), unit="run", disable=args.json or not sys.stderr.isatty())
    meta = {
        "fidelity": args.fidelity,
        "world": config.world.engine,
        "seeds": args.seeds,
        "workspace": args.workspace,
    }
    try:
        with run_dir:
            summary = run_sweep(
                tasks,
                out,
                workers=args.workers,
                scheduler=args.scheduler,
                on_result=lambda r: bar.update(1),
                meta=meta,
            )
    finally:
        bar.close()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        info = summary["sweep"]
        print(table(summary))
        print(f"{info['runs']} runs in {info['wall_time_s']:.1f} s; results in {out}")
    return 0
