"""``hbvs bench``: per-frame latency of the front ends and simulation speed, on one core.

Latency is measured on rendered views along a path from the report's start towards the target,
each front end on the same frames, interleaved frame by frame so that machine load hits them
alike; the plain OpenCV baseline (SIFT on the current frame, brute-force k-NN matching with the
ratio test against the target's descriptors computed once, ``cv2.findHomography`` with RANSAC)
is timed in the same run. OpenCV is limited to one thread. Medians and 90th percentiles.

Simulation speed is of the default run from the report's start, 8 simulated seconds, per
fidelity: ``image`` with features matched on every frame (``[vision] frontend = "features"``),
``image_tracking`` with the default tracking front end, one after the other in the same run;
steps per second of wall time, building the world and the first full match included.

JSON keys (stable): ``latency_ms.<W>x<H>.<sift|orb|tracking|baseline>.<median|p90>``,
``sim_steps_per_s.<model|points|image|image_tracking>`` and, where MuJoCo runs,
``sim_steps_per_s.<mujoco_points|mujoco_image|mujoco_physics>`` (the last in physics steps),
``ratios.<W>x<H>.<sift_over_tracking|
sift_over_baseline>``, ``ratios.image_tracking_over_image``, ``frames``, ``threads``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.scene import Scene, newspaper_texture, wall_plane
from hbvs.sim.world import Wall
from hbvs.vision.estimator import Estimator
from hbvs.vision.params import EstimatorParams
from hbvs.vision.tracking import TrackingEstimator


def _path(n: int) -> list[Pose]:
    """``n`` poses from the report's start towards the target."""
    return [
        Pose.from_degrees(0.12 * (1 - s), -0.40 * (1 - s), 20 * (1 - s))
        for s in np.linspace(0.0, 0.9, n)
    ]


def _renderer(camera: Camera) -> Renderer:
    wall = Wall(0.5)
    scene = Scene((wall_plane(wall, newspaper_texture(1800, 1200, seed=0)),))
    return Renderer(scene, camera, SensorEffects(noise_std=2.0), np.random.default_rng(0))


def frames(camera: Camera, n: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """The target and ``n`` views along a path from the report's start towards the target."""
    r = _renderer(camera)
    return r.render(Pose(0.0, 0.0, 0.0)), [r.render(p) for p in _path(n)]


def opencv_baseline(target: np.ndarray, nfeatures: int = 2000) -> Callable[[np.ndarray], Any]:
    """The plain OpenCV pipeline, with the target's features computed once."""
    sift = cv2.SIFT_create(nfeatures=nfeatures)
    tkp, tdesc = sift.detectAndCompute(target, None)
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


def _stats(values: list[float]) -> dict[str, float]:
    return {
        "median": 1000.0 * statistics.median(values),
        "p90": 1000.0 * float(np.percentile(values, 90)),
    }


def latency(width: int, height: int, n: int) -> dict[str, dict[str, float]]:
    """Per-frame latency (ms) of each front end at one resolution (views rendered one at a
    time, untimed, so that memory does not grow with ``n``).
    """
    camera = Camera.from_fov(width, height, 60.0)
    renderer = _renderer(camera)
    target = renderer.render(Pose(0.0, 0.0, 0.0))
    runners: dict[str, Callable[[np.ndarray], Any]] = {
        "sift": Estimator(target, camera, EstimatorParams()).estimate,
        "orb": Estimator(
            target, camera, EstimatorParams(features={"detector": "orb", "max_features": 2000})
        ).estimate,
        "tracking": TrackingEstimator(target, camera, EstimatorParams()).estimate,
        "baseline": opencv_baseline(target),
    }
    times: dict[str, list[float]] = {k: [] for k in runners}
    for pose in _path(n):  # one view at a time: memory stays flat however many frames
        img = renderer.render(pose)
        for name, run in runners.items():
            t0 = time.perf_counter()
            run(img)
            times[name].append(time.perf_counter() - t0)
    return {name: _stats(ts) for name, ts in times.items()}


#: The simulations timed: key, fidelity, front end, world engine.
SIM_RUNS = (
    ("model", "model", "tracking", "kinematic"),
    ("points", "points", "tracking", "kinematic"),
    ("image", "image", "features", "kinematic"),
    ("image_tracking", "image", "tracking", "kinematic"),
    ("mujoco_points", "points", "tracking", "mujoco"),
    ("mujoco_image", "image", "tracking", "mujoco"),
)


def sim_speed(duration_s: float = 8.0, mujoco: bool = True) -> dict[str, float]:
    """Simulated steps per second of a run from the report's start, per fidelity, front end
    and world engine (no log; the world's building included); with ``mujoco``, also the
    MuJoCo world's physics steps per second (``mujoco_physics``, the robot driving, nothing
    rendered).
    """
    from hbvs.config import resolve_config
    from hbvs.sim.run import simulate

    out = {}
    for key, fidelity, frontend, engine in SIM_RUNS:
        if engine == "mujoco" and not mujoco:
            continue
        over = {"fidelity": fidelity, "loop": {"duration_s": duration_s}}
        over |= {"vision": {"frontend": frontend}, "world": {"engine": engine}}
        cfg = resolve_config(overrides=over)
        t0 = time.perf_counter()
        s = simulate(cfg, None, figures=False)
        out[key] = s["iterations"] / (time.perf_counter() - t0)
    if mujoco:
        out["mujoco_physics"] = physics_speed()
    return out


def physics_speed(steps: int = 5000) -> float:
    """MuJoCo physics steps per second of wall time: the default world, the robot turning on a
    curve at half its wheel speed (contacts active), nothing rendered.
    """
    from hbvs.config import resolve_config
    from hbvs.sim.build import build_camera, build_physics, make_wall
    from hbvs.sim.world import World

    cfg = resolve_config(overrides={"world": {"engine": "mujoco"}})
    world = World(build_camera(cfg), make_wall(cfg.scene), cfg.start.pose())
    physics = build_physics(cfg, world)
    assert physics is not None
    physics.set_wheels(2.0, 3.0)
    t0 = time.perf_counter()
    physics.advance(steps * cfg.world.timestep_s)
    return steps / (time.perf_counter() - t0)


def run_bench(n_frames: int = 30, threads: int = 1) -> dict[str, Any]:
    """Everything ``hbvs bench`` reports (the MuJoCo world's speeds where it can run here)."""
    from hbvs.core.errors import ConfigError
    from hbvs.sim.gl import check_rendering

    try:
        check_rendering()
        mujoco = True
    except ConfigError:
        mujoco = False
    previous = cv2.getNumThreads()
    cv2.setNumThreads(threads)
    try:
        lat = {f"{w}x{h}": latency(w, h, n_frames) for w, h in ((320, 240), (640, 480))}
        speed = sim_speed(mujoco=mujoco)
    finally:
        cv2.setNumThreads(previous)
    ratios = {
        size: {
            "sift_over_tracking": r["sift"]["median"] / r["tracking"]["median"],
            "sift_over_baseline": r["sift"]["median"] / r["baseline"]["median"],
        }
        for size, r in lat.items()
    }
    ratios["image_tracking_over_image"] = speed["image_tracking"] / speed["image"]
    return {
        "latency_ms": lat,
        "ratios": ratios,
        "sim_steps_per_s": speed,
        "frames": n_frames,
        "threads": threads,
    }


def format_bench(res: dict[str, Any]) -> str:
    """The bench results as a small text table."""
    lines = [
        f"per-frame latency, ms (median / p90 over {res['frames']} frames, "
        f"{res['threads']} OpenCV thread(s))"
    ]
    for size, r in res["latency_ms"].items():
        cells = "  ".join(f"{k} {v['median']:.1f}/{v['p90']:.1f}" for k, v in r.items())
        ratio = res["ratios"][size]
        lines.append(
            f"  {size}: {cells}  (sift/tracking {ratio['sift_over_tracking']:.1f}x, "
            f"sift/baseline {ratio['sift_over_baseline']:.2f})"
        )
    s = res["sim_steps_per_s"]
    lines.append(
        f"simulated steps/s: model {s['model']:.0f}, points {s['points']:.0f}, "
        f"image {s['image_tracking']:.1f} (tracking), {s['image']:.1f} (features every frame; "
        f"tracking {res['ratios']['image_tracking_over_image']:.1f}x)"
    )
    if "mujoco_image" in s:
        lines.append(
            f"MuJoCo world: simulated steps/s points {s['mujoco_points']:.0f}, image "
            f"{s['mujoco_image']:.1f} (tracking); physics {s['mujoco_physics']:.0f} steps/s"
        )
    else:
        lines.append("MuJoCo world: not measured (pip install 'hbvs[mujoco]' and an EGL/OSMesa)")
    return "\n".join(lines)
