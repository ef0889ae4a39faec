"""Configuration from the command line: a configuration file, then the flags over it."""

from __future__ import annotations

import argparse
from typing import Any


def run_config(args: argparse.Namespace) -> Any:
    """The configuration of ``run`` and ``replay``: the file, then the flags."""
    from hbvs.config import resolve_config

    over: dict[str, Any] = {}
    if args.controller:
        over["controller"] = {"name": args.controller}
    if args.rate:
        over["loop"] = {"rate_hz": args.rate}
    if args.duration:
        over.setdefault("loop", {})["duration_s"] = args.duration
    return resolve_config(args.config, over)
