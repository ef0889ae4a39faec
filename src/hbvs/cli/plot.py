"""``hbvs plot``: redraw the figures of a run folder."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from hbvs.cli.args import path_arg

#: The figures ``hbvs plot`` writes into the run folder.
FIGURES = ("outputs.png", "commands.png", "epipoles.png", "path.png")


def add_parser(sub: Any) -> None:
    """Register ``plot`` and its options."""
    plot = sub.add_parser(
        "plot",
        help="redraw the figures of a run folder",
        description="Redraw the figures of a run folder from its log.csv and config.toml. "
        "Rows of a damaged log (cut short by a crash or kill -9, bytes that are not text) are "
        "left out, and a line on stderr says which.",
    )
    plot.add_argument("run_dir", type=path_arg, help="a folder written by simulate or run")
    plot.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs plot``."""
    from hbvs.core.errors import InputError
    from hbvs.record.figures import describe_skipped, draw_figures
    from hbvs.record.outputs import IMAGE_OUT_SUFFIXES, output_file

    folder = args.run_dir
    if not folder.exists():
        raise InputError(f"{folder} does not exist: give a run folder (it holds log.csv)")
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder: give the run folder that holds log.csv")
    if not (folder / "log.csv").is_file():
        raise InputError(f"no log.csv in {folder}: is it a run folder?")
    inputs = [folder / "log.csv", folder / "config.toml"]
    for name in FIGURES:  # before drawing: a folder or a device in the way is one line
        output_file(folder / name, f"figure {name}", IMAGE_OUT_SUFFIXES, inputs=inputs)
    figures = draw_figures(folder)
    for path in figures.paths:
        print(path)
    if figures.skipped:
        print(f"hbvs plot: {describe_skipped(figures.skipped)}", file=sys.stderr)
    return 0
