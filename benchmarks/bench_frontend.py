"""Per-frame time of the vision front end against a plain OpenCV baseline in the same run.

Front end: ``Estimator.estimate`` with its defaults (SIFT, ratio test, one-to-one check,
MAGSAC++ and our DLT refit, up to two guarded rectify-and-track passes, homography epipoles).
Beside it, in the same run: the same front end without the rectify-and-track passes
(``refine_passes = 0``), to show what the refinement costs, and the baseline
``hbvs.studies.bench.opencv_baseline`` (SIFT, brute-force matching, ``cv2.findHomography``).
Frames: rendered views along a path from the report's start; all three are timed on each frame
in turn, and the medians and their ratios are reported, with the median time of the passes
themselves (the ``refine`` stage timing). OpenCV keeps its default threads here (``hbvs bench``
measures on one core).

Run: ``python benchmarks/bench_frontend.py [--frames 24] [--json]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from hbvs.core.camera import Camera
from hbvs.studies.bench import frames, opencv_baseline
from hbvs.vision.estimator import Estimator, EstimatorParams


def bench(width: int, height: int, n: int) -> dict:
    camera = Camera.from_fov(width, height, 60.0)
    target, views = frames(camera, n)
    est = Estimator(target, camera, EstimatorParams())
    unrefined = Estimator(target, camera, EstimatorParams(refine_passes=0))
    base = opencv_baseline(target)
    ours, plain, theirs, refine = [], [], [], []
    for img in views:
        t0 = time.perf_counter()
        result = est.estimate(img)
        t1 = time.perf_counter()
        unrefined.estimate(img)
        t2 = time.perf_counter()
        base(img)
        t3 = time.perf_counter()
        ours.append(t1 - t0)
        plain.append(t2 - t1)
        theirs.append(t3 - t2)
        refine.append(result.timings_s.get("refine", 0.0))
    o, p, b = (statistics.median(v) for v in (ours, plain, theirs))
    return {
        "frames": n,
        "max_passes": EstimatorParams().refine_passes,
        "frontend_ms": 1000 * o,
        "unrefined_ms": 1000 * p,
        "refine_ms": 1000 * statistics.median(refine),
        "baseline_ms": 1000 * b,
        "ratio": o / b,
        "refined_over_unrefined": o / p,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = {f"{w}x{h}": bench(w, h, args.frames) for w, h in ((320, 240), (640, 480))}
    if args.json:
        print(json.dumps(res, indent=2))
        return
    for size, r in res.items():
        print(
            f"{size}: front end {r['frontend_ms']:.1f} ms (up to {r['max_passes']} passes, "
            f"{r['refine_ms']:.1f} ms), without them {r['unrefined_ms']:.1f} ms "
            f"(x{r['refined_over_unrefined']:.2f}), baseline {r['baseline_ms']:.1f} ms, "
            f"ratio {r['ratio']:.2f} (median of {r['frames']} frames)"
        )


if __name__ == "__main__":
    main()
