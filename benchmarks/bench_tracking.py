"""Tracking against SIFT every frame over a 300-frame rendered approach, on one OpenCV thread.

Reports the per-frame latency of both (median, p90; interleaved frame by frame so that load
hits both alike), their ratio, and how far the tracked homography is from SIFT's on each frame
(mean transfer distance of the four image corners: mean and max over the frames), and from the
closed form of the true pose; and how often the tracker matched in full (``anchors``) and
checked its homography against the target (``checks``).

Run: ``python benchmarks/bench_tracking.py [--frames 300] [--json]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, homography_from_pose, transfer_distance
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.scene import Scene, newspaper_texture, wall_plane
from hbvs.sim.world import Wall
from hbvs.vision.estimator import Estimator, EstimatorParams
from hbvs.vision.tracking import TrackingEstimator


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    cam = Camera.from_fov(640, 480, 60.0)
    scene = Scene((wall_plane(Wall(0.5), newspaper_texture(1800, 1200, seed=0)),))
    r = Renderer(scene, cam, SensorEffects(noise_std=2.0), np.random.default_rng(0))
    target = r.render(Pose(0.0, 0.0, 0.0))
    path = [
        Pose.from_degrees(0.12 * (1 - s), -0.40 * (1 - s), 20 * (1 - s))
        for s in np.linspace(0, 0.95, args.frames)
    ]
    sift = Estimator(target, cam, EstimatorParams())
    trk = TrackingEstimator(target, cam, EstimatorParams())
    corners = cam.corners()
    t_sift, t_trk, diff, truth = [], [], [], []
    for pose in path:
        img = r.render(pose)
        t0 = time.perf_counter()
        a = sift.estimate(img)
        t1 = time.perf_counter()
        b = trk.estimate(img)
        t2 = time.perf_counter()
        t_sift.append(t1 - t0)
        t_trk.append(t2 - t1)
        diff.append(transfer_distance(a.H_pixels, b.H_pixels, corners))
        H = homography_from_pose(pose, cam.K, 0.5)
        truth.append(transfer_distance(b.H_pixels, H, corners))
    res = {
        "frames": args.frames,
        "sift_ms": {
            "median": 1000 * statistics.median(t_sift),
            "p90": 1000 * float(np.percentile(t_sift, 90)),
        },
        "tracking_ms": {
            "median": 1000 * statistics.median(t_trk),
            "p90": 1000 * float(np.percentile(t_trk, 90)),
        },
        "speedup": statistics.median(t_sift) / statistics.median(t_trk),
        "tracking_vs_sift_px": {"mean": float(np.mean(diff)), "max": float(np.max(diff))},
        "tracking_vs_truth_px": {"mean": float(np.mean(truth)), "max": float(np.max(truth))},
        "anchors": trk.anchors,
        "checks": trk.checks,
    }
    print(
        json.dumps(res, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in res.items())
    )


if __name__ == "__main__":
    main()
