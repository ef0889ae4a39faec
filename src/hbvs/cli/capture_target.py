"""``hbvs capture-target``: grab a target image, refusing one with too little texture."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hbvs.cli.args import FILE_OVERWRITE_HELP, non_negative, path_arg, positive


def add_parser(sub: Any) -> None:
    """Register ``capture-target`` and its options."""
    ct = sub.add_parser("capture-target", help="grab a target image from the camera")
    ct.add_argument(
        "--camera", required=True, help="device index, file, URL, pipeline, folder or ros2:TOPIC"
    )
    ct.add_argument(
        "--out", type=path_arg, required=True, help="the image to write (.png, .jpg, ...)"
    )
    ct.add_argument("--min-features", type=positive(int, most=100_000), default=200)
    ct.add_argument(
        "--skip",
        type=non_negative(int, most=1000),
        default=5,
        help="frames to let settle (default 5; a still image or a short video gives its last)",
    )
    ct.add_argument("--overwrite", action="store_true", help=FILE_OVERWRITE_HELP)
    ct.set_defaults(func=run, usage_error=ct.error)


def run(args: argparse.Namespace) -> int:
    """``hbvs capture-target``: grab a frame, check it has texture enough, save it."""
    import cv2

    from hbvs.core.errors import InputError, SourceEnded
    from hbvs.record.outputs import IMAGE_OUT_SUFFIXES, output_file, replace_link
    from hbvs.sources.camera import open_live_camera
    from hbvs.vision.features import FeatureParams, detect

    features = FeatureParams()
    most = features.max_features  # what detection keeps: a higher bar is never met
    if args.min_features > most:
        args.usage_error(
            f"--min-features {args.min_features} is more than the {most} features an image "
            f"keeps: give at most {most}"
        )
    camera = Path(args.camera) if args.camera.strip() and "\0" not in args.camera else None
    output_file(  # before the camera opens: never the video or the folder being read
        args.out,
        "--out",
        IMAGE_OUT_SUFFIXES,
        inputs=[camera] if camera is not None and camera.is_file() else [],
        folders=[camera] if camera is not None and camera.is_dir() else [],
        overwrite=args.overwrite,
    )
    source = open_live_camera(args.camera, fresh=False)
    image, frames = None, 0
    try:
        for _ in range(args.skip + 1):  # the first --skip let auto exposure settle
            try:
                _, image = source.read()
            except SourceEnded:
                if image is None:
                    raise
                break  # a still image or a short recording: its last frame is the target
            frames += 1
    finally:
        source.close()
    assert image is not None
    ended = f"; the source ended after {frames} frame(s)" if frames < args.skip + 1 else ""
    n = len(detect(image, features))
    if n < args.min_features:
        raise InputError(
            f"refusing this target: {n} SIFT features, need {args.min_features}; point the camera "
            "at a textured, well-lit view (a newspaper on the wall works) and try again"
        )
    try:
        written = cv2.imwrite(str(replace_link(args.out)), image)
    except cv2.error:
        written = False
    if not written:
        raise InputError(f"cannot write {args.out}")
    print(f"target saved: {args.out} ({image.shape[1]}x{image.shape[0]}, {n} features{ended})")
    return 0
