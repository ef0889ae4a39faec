"""``hbvs bench``: per-frame latency of the front ends and simulation speed."""

from __future__ import annotations

import argparse
import json
from typing import Any

from hbvs.cli.args import positive

#: Most frames per resolution (each takes a few tens of milliseconds per front end).
MAX_FRAMES = 1000
#: Most OpenCV threads.
MAX_THREADS = 256


def add_parser(sub: Any) -> None:
    """Register ``bench`` and its options."""
    bn = sub.add_parser(
        "bench",
        help="per-frame latency of the front ends and simulation speed on one core",
        description="Latency (median, p90) at 320x240 and 640x480 for SIFT every frame, ORB, "
        "tracking and a plain OpenCV baseline timed in the same run; simulated steps per second "
        "in model, points and image fidelity (image with the tracking front end and with "
        "features matched on every frame).",
    )
    bn.add_argument(
        "--frames",
        type=positive(int, most=MAX_FRAMES),
        default=30,
        help=f"frames per resolution (at most {MAX_FRAMES})",
    )
    bn.add_argument(
        "--threads",
        type=positive(int, most=MAX_THREADS),
        default=1,
        help=f"OpenCV threads (at most {MAX_THREADS})",
    )
    bn.add_argument("--json", action="store_true")
    bn.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs bench``."""
    from hbvs.studies.bench import format_bench, run_bench

    res = run_bench(args.frames, args.threads)
    print(json.dumps(res, indent=2) if args.json else format_bench(res))
    return 0
