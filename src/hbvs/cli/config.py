"""``hbvs config``: print the configuration (defaults, or a file's, resolved) as TOML."""

from __future__ import annotations

import argparse
from typing import Any

from hbvs.cli.args import path_arg


def add_parser(sub: Any) -> None:
    """Register ``config`` and its options."""
    config = sub.add_parser(
        "config", help="print the configuration (defaults, or a file's, resolved) as TOML"
    )
    config.add_argument("--config", type=path_arg, help="TOML file to resolve and check")
    config.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs config``."""
    from hbvs.config import dump_config, resolve_config

    print(dump_config(resolve_config(args.config)), end="")
    return 0
