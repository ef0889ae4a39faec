"""Configuration from the command line: a configuration file, then the flags over it."""

from __future__ import annotations

import argparse
from typing import Any


def resolve_flags(path: Any, over: dict[str, Any]) -> Any:
    """:func:`~hbvs.config.resolve_config` of a file and the command line's values over it.

    Raises
    ------
    UsageError
        The file alone is valid, so a value given on the command line is out of range (exit
        status 2, as for any bad option).
    ConfigError
        The file itself is not.
    """
    from hbvs.config import resolve_config
    from hbvs.core.errors import ConfigError, UsageError

    try:
        return resolve_config(path, over)
    except ConfigError as exc:
        if over:
            try:
                resolve_config(path)
            except ConfigError:
                raise exc from None
            raise UsageError(str(exc).replace("invalid configuration: ", "")) from None
        raise


def run_config(args: argparse.Namespace) -> Any:
    """The configuration of ``run`` and ``replay``: the file, then the flags."""
    over: dict[str, Any] = {}
    if args.controller:
        over["controller"] = {"name": args.controller}
    if args.rate:
        over["loop"] = {"rate_hz": args.rate}
    if args.duration:
        over.setdefault("loop", {})["duration_s"] = args.duration
    return resolve_flags(args.config, over)
