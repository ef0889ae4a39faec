"""``hbvs routes``: the route study: teach shapes, repeat them under faults, with hbvs and the
baselines; a table, a summary and figures.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from hbvs.cli.args import (
    OVERWRITE_HELP,
    non_negative,
    path_arg,
    positive,
    world_options,
    world_overrides,
)


def add_parser(sub: Any) -> None:
    """Register ``routes`` and its options."""
    from hbvs.route.shapes import SHAPES
    from hbvs.studies.routes import METHODS, ROUTE_FAULTS

    rt = sub.add_parser(
        "routes",
        help="the route study: teach and repeat shapes under faults, beside the baselines",
        description="Teach each shape (one route per seed), then repeat it under each fault "
        "with each method, in simulation; write runs.csv (a row a repeat), summary.json "
        "(completion, cross-track error against the taught path, final error at the last key, "
        "time against the teaching, by fault and method), route_SHAPE.png, and print the "
        f"table. Shapes: {', '.join(SHAPES)}. Faults: {', '.join(ROUTE_FAULTS)}. Methods: "
        f"{', '.join(METHODS)}.",
    )
    rt.add_argument("--shapes", default="all", help="comma-separated shapes, or all (default)")
    rt.add_argument("--seeds", type=positive(int, 1000), default=1, help="routes per shape")
    rt.add_argument(
        "--first-seed",
        type=non_negative(int, most=1_000_000),
        default=0,
        metavar="N",
        help="the first route's seed (default 0): --first-seed 5 --seeds 5 is seeds 5 to 9",
    )
    rt.add_argument("--faults", default="none", help="comma-separated faults, or all")
    rt.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods")
    rt.add_argument("--fidelity", choices=["points", "image"], default="image")
    world_options(rt)
    rt.add_argument("--config", type=path_arg, help="TOML file for everything else")
    rt.add_argument("--workers", type=positive(int, 1024), help="local processes (default all)")
    rt.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, tcp://host:8786")
    rt.add_argument("--out", type=path_arg, help="output folder (default runs/routes-DATE-TIME)")
    rt.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    rt.add_argument("--no-figures", action="store_true", help="skip the figures")
    rt.add_argument("--json", action="store_true", help="print summary.json instead of the table")
    rt.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs routes``."""
    from hbvs.cli.configs import resolve_flags
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.route.shapes import SHAPES
    from hbvs.sim.build import check_engine
    from hbvs.studies.routes import METHODS, ROUTE_FAULTS, parse_names, run_study, table

    shapes = parse_names(args.shapes, tuple(SHAPES), "--shapes")
    faults = parse_names(args.faults, tuple(ROUTE_FAULTS), "--faults")
    methods = parse_names(args.methods, METHODS, "--methods")
    config = resolve_flags(args.config, {"fidelity": args.fidelity, **world_overrides(args)})
    check_engine(config)
    plan = OutputPlan.of(args, [args.config]).check()
    with claim_run_dir(plan.out, "routes", plan.overwrite, **plan.reads) as run_dir:
        summary = run_study(
            config.model_dump(mode="json"),
            run_dir.path,
            shapes,
            args.seeds,
            faults,
            methods,
            workers=args.workers,
            scheduler=args.scheduler,
            figures=not args.no_figures,
            first_seed=args.first_seed,
        )
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(table(summary["groups"]))
        print(f"study folder: {run_dir.path}")
    return 0
