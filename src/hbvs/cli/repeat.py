"""``hbvs repeat``: follow a taught route by its images (in simulation, in the arena).

Exit status: 0 the route was followed and the last key reached, 3 the run ended without it,
1 a bad input (a missing or damaged route, a route from another camera).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from hbvs.cli.args import parse_start, path_arg
from hbvs.cli.common import EXIT_NOT_REACHED
from hbvs.cli.teach import common_options, common_overrides


def add_parser(sub: Any) -> None:
    """Register ``repeat`` and its options."""
    rp = sub.add_parser(
        "repeat",
        help="follow a taught route by its key images and home at its last key",
        description="Repeat a route taught with hbvs teach, in simulation: start where it was "
        "taught (or --start-offset from there), find the place along the route from the images, "
        "steer on the lateral and heading error to the taught path through every key without "
        "stopping, and home at the last key with the fov_homing endgame. The configuration is "
        "the route's own (ROUTE/config.toml) unless --config names another. Its log holds the "
        "true pose (arena frame); the summary the cross-track error against the taught path. "
        "Exit status 0: the last key reached; 3: not reached.",
    )
    rp.add_argument("route", type=path_arg, help="the route folder (hbvs teach --out)")
    rp.add_argument(
        "--fidelity",
        choices=["points", "image"],
        help="as the route was taught (default: the route's configuration)",
    )
    rp.add_argument(
        "--start-offset",
        type=parse_start,
        metavar="X,Z,PHI_DEG",
        help="start this far from the taught start, in its frame (m right, m ahead, deg left)",
    )
    rp.add_argument(
        "--method",
        choices=["hbvs", "odometry", "heading"],
        default="hbvs",
        help="hbvs (default); or a baseline: odometry (replay the taught drive blind), heading "
        "(the same, steered by the key image's horizontal offset, as BearNav)",
    )
    common_options(rp, "repeat")
    rp.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs repeat``."""
    from hbvs.config import resolve_config
    from hbvs.core.geometry import Pose
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.route.folder import read_route
    from hbvs.sim.routes import NO_OFFSET, repeat

    route_dir = Path(args.route)
    read_route(route_dir, images=False)  # a clear line for a missing or damaged route, first
    config_file = args.config
    if config_file is None and (route_dir / "config.toml").is_file():
        config_file = route_dir / "config.toml"
    config = resolve_config(config_file, common_overrides(args))
    plan = OutputPlan.of(args, [config_file], [route_dir]).check()
    offset = NO_OFFSET
    if args.start_offset is not None:
        o = args.start_offset
        offset = Pose(o["x_m"], o["z_m"], math.radians(o["phi_deg"]))
    show = args.progress or (sys.stderr.isatty() and not args.json)
    with claim_run_dir(plan.out, "repeat", plan.overwrite, **plan.reads) as run_dir:
        summary = repeat(
            config,
            route_dir,
            run_dir.path,
            figures=not args.no_figures,
            progress=show,
            start_offset=offset,
            method=args.method,
        )
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        st, d = summary.state, summary.as_dict()
        fe = d["final_error"]
        rmse, worst = st["cross_track_rmse_m"], st["cross_track_max_m"]
        track = (
            f"cross-track {rmse * 1000:.1f} mm RMS, {worst * 1000:.1f} mm at most"
            if rmse is not None
            else "no cross-track error measured"
        )
        verdict = "last key reached" if d["reached_target"] else "last key NOT reached"
        print(
            f"repeated {st['keys']} keys in {summary.end_time_s:.1f} s "
            f"({st['repeat_over_teach']:.2f} x the teaching): {track}"
        )
        print(
            f"ended {summary.stop_reason}: error {fe['position_m'] * 1000:.2f} mm, "
            f"{fe['heading_deg']:.3f} deg: {verdict}"
        )
        print(f"run folder: {run_dir.path}")
    return 0 if summary["reached_target"] else EXIT_NOT_REACHED
