"""Corner errors on real photos and on pairs that model a zoom lens: plain OpenCV against hbvs.

Per pair, the mean corner error (pixels, the target's corners transferred by the estimate and by
the ground truth) of:

- ``plain``: plain OpenCV (SIFT 2000, ratio 0.8, ``cv2.findHomography`` with USAC_MAGSAC);
- ``fit``: hbvs's robust fit alone (``refine_passes = 0``);
- ``loose``: hbvs with the refinement judged as before issue 22 (grey levels as they are, any
  held-out gain kept: ``Estimator(..., strict=False)``);
- ``returned``: what ``Estimator.estimate`` returns by default.

A pair is ``within`` when ``returned <= max(1.05 plain, plain + 0.05)``; pairs where plain
OpenCV is more than 5 px off are not counted. The pairs are the Oxford graffiti pairs (real
photos, their own ground truth) and the zoom-lens pairs of ``tests/vision/optics.py`` (three
photos, zooms 1.3, 1.8 and 2.5, turns 0 and 20 degrees, zooming in and out; ``--offsets``
changes their random exposures).

Run from the repository's root: ``python benchmarks/accuracy_optics.py [--sizes 320x240,640x480]
[--offsets 0,7] [--markdown]``
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.vision.optics import zoom_lens_pair  # noqa: E402
from tests.vision.test_refine import PHOTOS, photo, plain_opencv  # noqa: E402

from hbvs.core.camera import Camera  # noqa: E402
from hbvs.core.geometry import transfer_distance  # noqa: E402
from hbvs.core.imageio import read_image  # noqa: E402
from hbvs.vision.estimator import Estimator, EstimatorParams  # noqa: E402

GRAFFITI = ROOT / "tests" / "data" / "oxford_graffiti"


def error(H: np.ndarray | None, truth: np.ndarray, corners: np.ndarray) -> float:
    return transfer_distance(H, truth, corners) if H is not None else math.inf


def measure(label: str, target: np.ndarray, current: np.ndarray, truth: np.ndarray) -> dict:
    h, w = target.shape[:2]
    camera = Camera.from_fov(w, h, 60.0)
    corners = camera.corners()
    H_cv, _ = plain_opencv(target, current)
    fit = Estimator(target, camera, EstimatorParams(refine_passes=0)).estimate(current)
    est = Estimator(target, camera, EstimatorParams()).estimate(current)
    # the refinement judged as before issue 22 (as the tracking front end still judges it)
    loose = Estimator(target, camera, EstimatorParams(), strict=False).estimate(current)
    row = {
        "pair": label,
        "plain": error(H_cv, truth, corners),
        "fit": error(fit.H_pixels, truth, corners),
        "loose": error(loose.H_pixels, truth, corners),
        "returned": error(est.H_pixels, truth, corners),
        "kept": any(r.accepted for r in est.refinements),
    }
    plain = row["plain"]
    row["counted"] = plain <= 5.0
    row["within"] = row["returned"] <= max(1.05 * plain, plain + 0.05)
    row["loose_within"] = row["loose"] <= max(1.05 * plain, plain + 0.05)
    return row


def pairs(sizes: list[tuple[int, int]], offsets: list[int]):
    for k in (2, 3):
        yield (
            f"graffiti 1->{k} (real)",
            read_image(GRAFFITI / "img1.png"),
            read_image(GRAFFITI / f"img{k}.png"),
            np.loadtxt(GRAFFITI / f"H1to{k}p"),
        )
    for size, offset, name in itertools.product(sizes, offsets, PHOTOS):
        for zoom, turn, direction in itertools.product((1.3, 1.8, 2.5), (0, 20), ("in", "out")):
            label = f"{name} {size[0]}x{size[1]} +{offset} zoom {zoom} turn {turn} {direction}"
            pair = zoom_lens_pair(photo(name), name, zoom, turn, direction, size, offset)
            yield (label, *pair)


#: Image sizes the study accepts (pixels): small enough to finish, large enough for SIFT.
SIZE_RANGE = (160, 1280)


def sizes_arg(text: str) -> list[tuple[int, int]]:
    """``WxH[,WxH...]``, each side within :data:`SIZE_RANGE`."""
    out = []
    for item in text.split(","):
        w, sep, h = item.strip().partition("x")
        if not (sep and w.isdigit() and h.isdigit()):
            raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT[,...], got {item!r}")
        lo, hi = SIZE_RANGE
        if not (lo <= int(w) <= hi and lo <= int(h) <= hi):
            raise argparse.ArgumentTypeError(f"each side from {lo} to {hi} pixels, got {item}")
        out.append((int(w), int(h)))
    return out


def offsets_arg(text: str) -> list[int]:
    """``N[,N...]``: whole numbers from 0 to 10^6 (the exposures' seeds are offset by them)."""
    items = [v.strip() for v in text.split(",")]
    if not all(v.isdigit() and int(v) <= 10**6 for v in items):
        raise argparse.ArgumentTypeError(f"expected whole numbers 0 to 1000000, got {text!r}")
    return [int(v) for v in items]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--sizes", type=sizes_arg, default=sizes_arg("320x240,640x480"))
    parser.add_argument("--offsets", type=offsets_arg, default=offsets_arg("0,7"))
    parser.add_argument("--markdown", action="store_true", help="one table row per pair")
    args = parser.parse_args()
    sizes, offsets = args.sizes, args.offsets
    rows = []
    if args.markdown:
        print("| pair | plain | fit | loose | returned | refinement | within |")
        print("|---|---|---|---|---|---|---|")
    for label, target, current, truth in pairs(sizes, offsets):
        r = measure(label, target, current, truth)
        rows.append(r)
        cells = [f"{r[k]:.3f}" for k in ("plain", "fit", "loose", "returned")]
        within = ("yes" if r["within"] else "**no**") if r["counted"] else "(not counted)"
        kept = "kept" if r["kept"] else "refused"
        if args.markdown:
            print(f"| {label} | " + " | ".join(cells) + f" | {kept} | {within} |", flush=True)
        else:
            print(f"{label}: " + " ".join(cells) + f" {kept} {within}", flush=True)
    counted = [r for r in rows if r["counted"]]
    print(
        f"\n{len(counted)} pairs counted: returned within the bound on "
        f"{sum(r['within'] for r in counted)}, the loose refinement on "
        f"{sum(r['loose_within'] for r in counted)}; mean corner error plain "
        f"{np.mean([r['plain'] for r in counted]):.3f} px, fit "
        f"{np.mean([r['fit'] for r in counted]):.3f}, loose "
        f"{np.mean([r['loose'] for r in counted]):.3f}, returned "
        f"{np.mean([r['returned'] for r in counted]):.3f}"
    )


if __name__ == "__main__":
    main()
