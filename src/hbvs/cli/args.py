"""The commands' argument parsing: the parser, value types, help texts, shared option sets.

Pure argparse: ``type=`` functions that refuse bad values with one line, and helpers that add
the options several commands share. What the parsed options then name lives elsewhere
(:mod:`hbvs.cli.configs`, :mod:`hbvs.cli.robot_args`, :mod:`hbvs.cli.common`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from pydantic import BaseModel

from hbvs.config.sections import LoopConfig

#: Options whose value is a comma-separated list of numbers that may start with a minus sign.
NUMBER_LIST_OPTIONS = ("--start", "--x", "--z", "--phi")
#: What ``--overwrite`` does for a command that writes one file (calibrate, estimate, ...).
FILE_OVERWRITE_HELP = (
    "replace the output file if it exists (without it, an existing file is refused)"
)
#: What ``--overwrite`` does, for every command that has it.
OVERWRITE_HELP = (
    "reuse an --out folder that holds files: take its lock (refused while another run holds "
    "it) and replace the run's own files there (config.toml, log.csv, summary.json, figures); "
    "other files are left alone"
)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, and which takes no abbreviated option
    (``--dur`` for ``--duration`` would silently mean something else once an option is added).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print the message on one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def join_negative_values(argv: Sequence[str]) -> list[str]:
    """Let ``--start -0.1,-0.4,20`` and ``--z -0.6,-0.3`` through (not taken for options)."""
    out: list[str] = []
    it = iter(argv)
    for token in it:
        if token in NUMBER_LIST_OPTIONS:
            value = next(it, None)
            out.append(token if value is None else f"{token}={value}")
        else:
            out.append(token)
    return out


def default(model: type[BaseModel], name: str) -> Any:
    """The default of a field of a settings model (help texts quote the models' defaults)."""
    return model.model_fields[name].get_default(call_default_factory=True)


def parse_start(text: str) -> dict[str, float]:
    """``"X,Z,PHI_DEG"`` (metres, metres, degrees) -> the ``[start]`` table."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected three numbers X,Z,PHI_DEG (metres, metres, degrees), got {text!r}"
        )
    return dict(zip(("x_m", "z_m", "phi_deg"), values, strict=True))


def _shown(value: float) -> str:
    return f"{value:,}" if isinstance(value, int) else f"{value:g}"


def number(
    kind: type,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    """An argparse type: a finite number of ``kind`` (``int`` or ``float``) within bounds.

    ``nan``, ``inf`` and numbers too large to hold are refused, as are values outside
    ``gt``/``ge`` (lower) and ``lt``/``le`` (upper); the message says the range.
    """

    def convert(text: str) -> Any:
        try:
            value = kind(text.strip())
        except (ValueError, OverflowError):
            noun = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r:.40}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r:.40}")
        if gt is not None and not value > gt:
            low = "must be positive" if gt == 0 else f"must be more than {_shown(gt)}"
            raise argparse.ArgumentTypeError(f"{low}, got {text!r:.40}")
        if ge is not None and not value >= ge:
            low = "must be zero or more" if ge == 0 else f"must be at least {_shown(ge)}"
            raise argparse.ArgumentTypeError(f"{low}, got {text!r:.40}")
        if lt is not None and not value < lt:
            raise argparse.ArgumentTypeError(f"must be less than {_shown(lt)}, got {text!r:.40}")
        if le is not None and not value <= le:
            raise argparse.ArgumentTypeError(f"must be at most {_shown(le)}, got {text!r:.40}")
        return value

    return convert


def positive(kind: type, most: float | None = None) -> Any:
    """An argparse type: a positive, finite number of ``kind`` (at most ``most``)."""
    return number(kind, gt=0, le=most)


def non_negative(kind: type, most: float | None = None) -> Any:
    """An argparse type: a finite number of ``kind``, zero or more (at most ``most``)."""
    return number(kind, ge=0, le=most)


def model_number(model: type[BaseModel], name: str) -> Any:
    """An argparse type with the type and bounds of a settings field, so that a flag and the
    configuration key it sets accept the same values.
    """
    info = model.model_fields[name]
    bounds: dict[str, float] = {}
    for meta in info.metadata:
        for key in ("gt", "ge", "lt", "le"):
            if getattr(meta, key, None) is not None:
                bounds[key] = getattr(meta, key)
    kind = int if info.annotation is int else float
    return number(kind, **bounds)


def path_arg(text: str) -> Path:
    """An argparse type: a path that is not empty (``""`` would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"a path cannot hold a NUL character: {text!r:.40}")
    return Path(text)


def run_options(p: argparse.ArgumentParser, calibration_required: bool = True) -> None:
    """What ``run`` and ``replay`` share: target, calibration, controller, loop, output."""
    p.add_argument("--target", type=path_arg, required=True, help="the target image")
    p.add_argument(
        "--calibration", type=path_arg, required=calibration_required, help="camera calibration"
    )
    p.add_argument("--controller", choices=["fov_homing", "improved", "seed", "polar", "nmpc"])
    p.add_argument("--config", type=path_arg, help="TOML file (controller, vision, loop)")
    p.add_argument("--rate", type=model_number(LoopConfig, "rate_hz"), metavar="HZ")
    p.add_argument("--duration", type=model_number(LoopConfig, "duration_s"), metavar="SECONDS")
    p.add_argument("--out", type=path_arg, help="run folder (default runs/COMMAND-DATE-TIME)")
    p.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    p.add_argument("--json", action="store_true")
    rerun_option(p)


def rerun_option(p: argparse.ArgumentParser) -> None:
    """``--rerun FILE.rrd``: a Rerun recording of the run (``simulate``, ``run``, ``replay``)."""
    p.add_argument(
        "--rerun",
        type=path_arg,
        metavar="FILE.rrd",
        help="write a Rerun recording of the run (needs hbvs[rerun]; open it with 'rerun "
        "FILE.rrd'): camera image with inlier matches and the target's outline, the target "
        "image, estimated (and in simulation true) path from above, h13/h33 and their "
        "references, v/w sent, status, on one timeline; an existing file is replaced only "
        "with --overwrite",
    )


def world_options(p: argparse.ArgumentParser) -> None:
    """``--world`` and ``--floor-friction``: which engine simulates the world."""
    from hbvs.config.world import ENGINES, WorldConfig

    p.add_argument(
        "--world",
        choices=ENGINES,
        help="kinematic: the exact unicycle and the plane renderer (default); mujoco: the "
        "robot as a physical body and MuJoCo's renderer (needs hbvs[mujoco])",
    )
    p.add_argument(
        "--floor-friction",
        type=model_number(WorldConfig, "floor_friction"),
        metavar="MU",
        help=f"wheel-floor friction in the MuJoCo world (default "
        f"{default(WorldConfig, 'floor_friction'):g})",
    )


def world_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The ``[world]`` table the world flags set (empty when none was given)."""
    world: dict[str, Any] = {}
    if args.world is not None:
        world["engine"] = args.world
    if args.floor_friction is not None:
        world["floor_friction"] = args.floor_friction
    return {"world": world} if world else {}
