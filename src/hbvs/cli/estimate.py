"""``hbvs estimate``: homography, outputs, epipoles and pose of one image pair."""

from __future__ import annotations

import argparse
import json
from typing import Any

from hbvs.cli.args import FILE_OVERWRITE_HELP, default, model_number, path_arg
from hbvs.vision.params import EstimatorParams


def add_parser(sub: Any) -> None:
    """Register ``estimate`` and its options."""
    est = sub.add_parser(
        "estimate",
        help="estimate the homography and epipoles between a target and a current image",
        description="Match a current image against a target image: robust homography, h13 and "
        "h33, and with a calibration the epipoles, psi and the pose up to the wall distance.",
    )
    est.add_argument("target", type=path_arg, help="the target image")
    est.add_argument("current", type=path_arg, help="the current image")
    est.add_argument("--calibration", type=path_arg, help="camera calibration (OpenCV or ROS YAML)")
    est.add_argument(
        "--epipoles",
        choices=["homography", "fundamental", "rig"],
        default=default(EstimatorParams, "epipoles"),
        help=f"epipole source (default: {default(EstimatorParams, 'epipoles')})",
    )
    est.add_argument("--detector", choices=["sift", "orb"], default="sift")
    est.add_argument(
        "--refine",
        type=model_number(EstimatorParams, "refine_passes"),
        default=default(EstimatorParams, "refine_passes"),
        metavar="N",
        help=f"rectify-and-rematch passes (default {default(EstimatorParams, 'refine_passes')}:"
        " accurate on oblique views)",
    )
    est.add_argument(
        "--wall-tilt",
        type=model_number(EstimatorParams, "wall_tilt_deg"),
        default=default(EstimatorParams, "wall_tilt_deg"),
        metavar="DEG",
        help="prior on the wall's turn about the vertical (default 0: facing the target)",
    )
    est.add_argument(
        "--draw",
        type=path_arg,
        metavar="OUT.png",
        help="draw matches and outline (an image file; never one of the inputs)",
    )
    est.add_argument("--json", action="store_true", help="print JSON")
    est.add_argument("--overwrite", action="store_true", help=FILE_OVERWRITE_HELP)
    est.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs estimate``."""
    import cv2

    from hbvs.core.camera import Camera
    from hbvs.core.camera_files import load_camera
    from hbvs.core.errors import InputError
    from hbvs.core.imageio import read_image
    from hbvs.record.outputs import IMAGE_OUT_SUFFIXES, output_file, replace_link
    from hbvs.vision.draw import draw_estimate
    from hbvs.vision.estimator import estimate_pair

    if args.draw is not None:  # before any work: a refused path leaves nothing behind
        inputs = (args.target, args.current, args.calibration)
        output_file(
            args.draw, "--draw", IMAGE_OUT_SUFFIXES, inputs=inputs, overwrite=args.overwrite
        )
    target = read_image(args.target)
    current = read_image(args.current)
    calibrated = args.calibration is not None
    if calibrated:
        camera = load_camera(args.calibration)
        camera.check_image_size(target.shape[1], target.shape[0], "target image")
    else:
        if target.shape[:2] != current.shape[:2]:
            raise InputError(
                f"the images differ in size ({target.shape[1]}x{target.shape[0]} and "
                f"{current.shape[1]}x{current.shape[0]}): use images of one camera"
            )
        camera = Camera.from_fov(target.shape[1], target.shape[0], 60.0)
    params = EstimatorParams.checked(
        features={"detector": args.detector},
        epipoles=args.epipoles if calibrated else "homography",
        refine_passes=args.refine,
        wall_tilt_deg=args.wall_tilt,
    )
    est = estimate_pair(target, current, camera, params)
    doc = est.to_dict(camera, calibrated, args.epipoles)
    if args.draw is not None:
        picture = draw_estimate(
            target,
            current,
            est.matches,
            est.fit.inliers if est.fit else None,
            est.H_pixels,
            camera.corners(),
        )
        try:
            written = cv2.imwrite(str(replace_link(args.draw)), picture)
        except cv2.error:
            written = False
        if not written:
            raise InputError(f"cannot write the drawing to {args.draw}")
        doc["drawing"] = str(args.draw)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print_estimate(doc)
    return 0


def print_estimate(doc: dict[str, Any]) -> None:
    """The estimate document as a few lines of text."""
    print(
        f"matches {doc['matches']}, inliers {doc['inliers']} ({doc['inlier_ratio']:.0%}), "
        f"RMS {doc['rms_px']:.2f} px"
    )
    print(f"h13 {doc['h13']:.3f} px, h33 {doc['h33']:.5f}")
    for key, unit in (("e_cx", " px"), ("e_tx", " px"), ("psi_deg", " deg")):
        value = doc[key]
        shown = f"{value:.3f}{unit}" if value is not None else f"- ({doc['reasons'][key]})"
        print(f"{key} {shown}")
    ps = doc["pose_scaled"]
    if ps is not None:
        print(
            f"pose / d: x {ps['x_over_d']:.4f}, z {ps['z_over_d']:.4f}, phi {ps['phi_deg']:.3f} deg"
            f" (wall turned {doc['wall_tilt_deg']:.1f} deg)"
        )
    if "drawing" in doc:
        print(f"drawing: {doc['drawing']}")
