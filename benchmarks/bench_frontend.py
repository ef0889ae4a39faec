"""Per-frame time of the vision front end against a plain OpenCV baseline in the same run.

Front end: ``hbvs.vision.estimator.Estimator.estimate`` with its defaults (SIFT, ratio test,
mutual check, MAGSAC++ and our DLT refit, one rectify-and-track pass, homography epipoles).
Baseline: SIFT on the current frame, brute-force k-NN matching with the ratio test against the
target's descriptors (computed once, as the front end does), ``cv2.findHomography`` with RANSAC.
Frames: rendered views along a path from the report's start towards the target. Each frame is
timed for both in turn (interleaved), the medians and their ratio are reported.

Run: ``python benchmarks/bench_frontend.py [--frames 24] [--json]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import cv2
import numpy as np

from hbvs.camera import Camera
from hbvs.geometry import Pose
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.scene import Scene, newspaper_texture, wall_plane
from hbvs.sim.world import Wall
from hbvs.vision.estimator import Estimator, EstimatorParams


def frames(camera: Camera, n: int) -> tuple[np.ndarray, list[np.ndarray]]:
    wall = Wall(0.5)
    scene = Scene((wall_plane(wall, newspaper_texture(1800, 1200, seed=0)),))
    r = Renderer(scene, camera, SensorEffects(noise_std=2.0), np.random.default_rng(0))
    path = [
        Pose.from_degrees(0.12 * (1 - s), -0.40 * (1 - s), 20 * (1 - s))
        for s in np.linspace(0, 0.9, n)
    ]
    return r.render(Pose(0, 0, 0)), [r.render(p) for p in path]


def baseline(target: np.ndarray):
    sift = cv2.SIFT_create(nfeatures=2000)
    _, tdesc = sift.detectAndCompute(target, None)
    tkp, _ = sift.detectAndCompute(target, None)
    tpts = np.float32([k.pt for k in tkp])
    bf = cv2.BFMatcher(cv2.NORM_L2)

    def run(img: np.ndarray) -> np.ndarray | None:
        kp, desc = sift.detectAndCompute(img, None)
        good = [m for m, n in bf.knnMatch(tdesc, desc, k=2) if m.distance < 0.8 * n.distance]
        src = tpts[[m.queryIdx for m in good]]
        dst = np.float32([kp[m.trainIdx].pt for m in good])
        H, _ = cv2.findHomography(src, dst, cv2.RANSAC, 3.0)
        return H

    return run


def bench(width: int, height: int, n: int) -> dict:
    camera = Camera.from_fov(width, height, 60.0)
    target, views = frames(camera, n)
    est = Estimator(target, camera, EstimatorParams())
    base = baseline(target)
    ours, theirs = [], []
    for img in views:
        t0 = time.perf_counter()
        est.estimate(img)
        t1 = time.perf_counter()
        base(img)
        t2 = time.perf_counter()
        ours.append(t1 - t0)
        theirs.append(t2 - t1)
    o, b = statistics.median(ours), statistics.median(theirs)
    return {"frames": n, "frontend_ms": 1000 * o, "baseline_ms": 1000 * b, "ratio": o / b}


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
            f"{size}: front end {r['frontend_ms']:.1f} ms, baseline {r['baseline_ms']:.1f} ms, "
            f"ratio {r['ratio']:.2f} (median of {r['frames']} frames)"
        )


if __name__ == "__main__":
    main()
