"""``hbvs calibrate``: intrinsic calibration from chessboard views."""

from __future__ import annotations

import argparse
import json
from typing import Any

from hbvs.cli.args import FILE_OVERWRITE_HELP, path_arg, positive

#: Most inner corners along a side of the board.
MAX_BOARD_CORNERS = 100


def parse_board(text: str) -> tuple[int, int]:
    """``"9x6"`` -> ``(9, 6)`` inner corners."""
    parts = text.lower().split("x")
    try:
        cols, rows = (int(p) for p in parts)
    except ValueError:
        cols = rows = 0
    if len(parts) != 2 or not (2 <= cols <= MAX_BOARD_CORNERS and 2 <= rows <= MAX_BOARD_CORNERS):
        raise argparse.ArgumentTypeError(
            f"--board needs inner corners as COLSxROWS, each 2 to {MAX_BOARD_CORNERS}, e.g. 9x6, "
            f"got {text!r:.40}"
        )
    return cols, rows


def add_parser(sub: Any) -> None:
    """Register ``calibrate`` and its options."""
    cal = sub.add_parser(
        "calibrate",
        help="calibrate a camera from chessboard views",
        description="Intrinsic calibration (OpenCV calibrateCamera) from views of a chessboard. "
        "Views that repeat another one (corners within 0.4% of the image diagonal) are dropped "
        "and counted; at least 3 distinct views are needed (10 to 20 are better). The output "
        "says how much of the image the boards covered.",
    )
    cal.add_argument("images", type=path_arg, nargs="+", help="views of the board")
    cal.add_argument(
        "--board",
        type=parse_board,
        required=True,
        metavar="COLSxROWS",
        help="inner corners, e.g. 9x6",
    )
    cal.add_argument(
        "--square",
        type=positive(float, most=10.0),
        required=True,
        metavar="M",
        help="square side, metres",
    )
    cal.add_argument(
        "--out",
        type=path_arg,
        required=True,
        help="calibration file to write (.yaml, .yml or .json; never one of the views)",
    )
    cal.add_argument("--format", choices=["opencv", "ros"], default="opencv")
    cal.add_argument("--fix-aspect", action="store_true", help="keep fx / fy = 1")
    cal.add_argument("--json", action="store_true", help="print JSON")
    cal.add_argument("--overwrite", action="store_true", help=FILE_OVERWRITE_HELP)
    cal.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs calibrate``."""
    from hbvs.core.camera_files import save_camera
    from hbvs.record.outputs import CALIBRATION_OUT_SUFFIXES, output_file
    from hbvs.vision.calibrate import calibrate

    suffixes = CALIBRATION_OUT_SUFFIXES[args.format]
    output_file(args.out, "--out", suffixes, inputs=args.images, overwrite=args.overwrite)
    result = calibrate(args.images, args.board, args.square, fix_aspect=args.fix_aspect)
    save_camera(result.camera, args.out, args.format, {"avg_reprojection_error": result.rms_px})
    cam = result.camera
    doc = {
        "out": str(args.out),
        "rms_px": result.rms_px,
        "fx": cam.K[0, 0],
        "fy": cam.K[1, 1],
        "cx": cam.K[0, 2],
        "cy": cam.K[1, 2],
        "distortion": cam.dist.tolist(),
        "image_size": [cam.width, cam.height],
        "per_view_px": result.per_view_px,
        "board_not_found": result.not_found,
        "duplicates": [{"view": v, "repeats": same} for v, same in result.duplicates],
        "coverage": result.coverage,
    }
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(
        f"views used {len(result.per_view_px)}, board not found in {len(result.not_found)}, "
        f"repeats dropped {len(result.duplicates)}"
    )
    for name in result.not_found:
        print(f"  not found: {name}")
    for name, same in result.duplicates:
        print(f"  repeats {same}: {name}")
    print(f"the boards covered {result.coverage:.0%} of the image")
    print(f"RMS reprojection error {result.rms_px:.3f} px")
    for name, err in result.per_view_px.items():
        print(f"  {err:6.3f} px  {name}")
    print(
        f"fx {cam.K[0, 0]:.2f}, fy {cam.K[1, 1]:.2f}, cx {cam.K[0, 2]:.2f}, cy {cam.K[1, 2]:.2f} px"
    )
    print(f"written: {args.out}")
    return 0
