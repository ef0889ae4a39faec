"""Simulated steps per second in model mode (the seed law), beside a bare baseline in the same run;
and where the time of an image-fidelity step goes, for both front ends.

The baseline is the least any model-mode step must do: the closed-form homography of the pose
and one exact unicycle step, with no controller, filters or log. The ratio says what the rest
of the loop costs. The image-fidelity part runs the default simulation (with its log) for
``--image-duration`` simulated seconds with the tracking front end and with features matched on
every frame, one OpenCV thread, and reports steps per second and the median per-stage times of
the log (``ms_sense`` is the rendered image and the front end together).
Run: ``python benchmarks/bench_sim.py [--repeats 7] [--image-duration 8] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import cv2

from hbvs.config import resolve_config
from hbvs.core.unicycle import integrate_unicycle
from hbvs.record.runlog import STAGES, read_log
from hbvs.sim.build import make_wall
from hbvs.sim.run import simulate
from hbvs.sim.world import World


def baseline_steps_per_s(steps: int) -> float:
    cfg = resolve_config()
    world = World(cfg.camera.camera(), make_wall(cfg.scene), cfg.start.pose())
    pose = world.start
    t0 = time.perf_counter()
    for _ in range(steps):
        world.homography(pose)
        pose = integrate_unicycle(pose, 0.01, 0.01, 0.1)
    return steps / (time.perf_counter() - t0)


def loop_steps_per_s(with_log: bool) -> tuple[float, int]:
    cfg = resolve_config(
        overrides={
            "fidelity": "model",
            "controller": {"name": "seed"},
            "noise": {"homography_px": 0.5, "epipole_px": 1.0},
        }
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) if with_log else None
        t0 = time.perf_counter()
        s = simulate(cfg, out, figures=False)
        return s["iterations"] / (time.perf_counter() - t0), s["iterations"]


#: The log's stage timings; a simulation has no capture stage.
IMAGE_STAGES = tuple(s for s in STAGES if s != "capture")


def image_step_ms(frontend: str, duration_s: float) -> dict:
    """Steps per second and median stage times (ms) of the default image-fidelity run."""
    cfg = resolve_config(
        overrides={"vision": {"frontend": frontend}, "loop": {"duration_s": duration_s}}
    )
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = simulate(cfg, Path(tmp), figures=False)
        rate = s["iterations"] / (time.perf_counter() - t0)
        log = read_log(Path(tmp) / "log.csv")
    ms = {}
    for stage in IMAGE_STAGES:
        values = [float(v) for v in log.get(f"ms_{stage}", []) if v]
        if values:
            ms[stage] = statistics.median(values)
    return {"steps_per_s": rate, "steps": s["iterations"], "median_ms": ms}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--image-duration", type=float, default=8.0, help="0: skip image fidelity")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    base, bare, logged = [], [], []
    for _ in range(args.repeats):  # interleaved, so that machine load hits all three alike
        rate, steps = loop_steps_per_s(with_log=False)
        bare.append(rate)
        logged.append(loop_steps_per_s(with_log=True)[0])
        base.append(baseline_steps_per_s(steps))
    res = {
        "repeats": args.repeats,
        "steps_per_run": steps,
        "baseline_steps_per_s": statistics.median(base),
        "model_loop_steps_per_s": statistics.median(bare),
        "model_loop_with_log_steps_per_s": statistics.median(logged),
    }
    res["loop_over_baseline"] = res["model_loop_steps_per_s"] / res["baseline_steps_per_s"]
    res["logged_over_baseline"] = (
        res["model_loop_with_log_steps_per_s"] / res["baseline_steps_per_s"]
    )
    image = {}
    if args.image_duration > 0:
        cv2.setNumThreads(1)
        image = {fe: image_step_ms(fe, args.image_duration) for fe in ("tracking", "features")}
        ratio = image["tracking"]["steps_per_s"] / image["features"]["steps_per_s"]
        image["tracking_over_features"] = ratio
    if args.json:
        print(json.dumps({**res, "image": image}, indent=2))
        return
    for k, v in res.items():
        print(f"{k:34s} {v:12.3f}" if isinstance(v, float) else f"{k:34s} {v:12d}")
    for fe in ("tracking", "features"):
        if fe in image:
            r = image[fe]
            stages = ", ".join(f"{k} {v:.1f}" for k, v in r["median_ms"].items())
            print(f"image, {fe:8s}: {r['steps_per_s']:8.1f} steps/s; median ms: {stages}")
    if image:
        print(f"image, tracking over features every frame: {image['tracking_over_features']:.1f}x")


if __name__ == "__main__":
    main()
