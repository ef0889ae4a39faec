"""The MuJoCo world beside the kinematic one, timed in the same run: one camera image rendered
by each (640x480, the default wall, the same poses along the report's approach, interleaved so
that machine load hits both alike), and the physics steps per second of the robot driving.

Medians and 90th percentiles over the frames; the ratio is MuJoCo's median over the plane
renderer's. Run: ``python benchmarks/bench_mujoco.py [--frames 40] [--json]`` (needs
``pip install "hbvs[mujoco]"``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

from hbvs.config import resolve_config
from hbvs.core.geometry import Pose
from hbvs.sim.build import build_camera, build_physics, build_scene, make_wall
from hbvs.sim.mujoco_world import MujocoRenderer
from hbvs.sim.render import Renderer
from hbvs.sim.world import World
from hbvs.studies.bench import physics_speed


def _stats(ts: list[float]) -> dict[str, float]:
    ms = sorted(1000.0 * t for t in ts)
    return {"median": statistics.median(ms), "p90": ms[int(0.9 * (len(ms) - 1))]}


def render_times(frames: int) -> dict[str, dict[str, float]]:
    config = resolve_config(overrides={"world": {"engine": "mujoco"}})
    world = World(build_camera(config), make_wall(config.scene), config.start.pose())
    renderers = {
        "kinematic": Renderer(build_scene(config).scene, world.camera),
        "mujoco": MujocoRenderer(build_physics(config, world), world.camera),
    }
    start = config.start.pose()
    times: dict[str, list[float]] = {name: [] for name in renderers}
    for k in range(frames + 1):
        s = k / frames
        pose = Pose(
            start.x * (1 - s), start.z * (1 - s), start.phi * (1 - s) + 0.1 * math.sin(7 * s)
        )
        for name, r in renderers.items():
            t0 = time.perf_counter()
            r.render(pose)
            if k:  # the first frame uploads textures: not timed
                times[name].append(time.perf_counter() - t0)
    return {name: _stats(ts) for name, ts in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    render = render_times(args.frames)
    physics = statistics.median(physics_speed() for _ in range(5))
    res = {
        "render_ms": render,
        "mujoco_over_kinematic": render["mujoco"]["median"] / render["kinematic"]["median"],
        "physics_steps_per_s": physics,
        "frames": args.frames,
    }
    if args.json:
        print(json.dumps(res, indent=2))
        return
    for name, r in render.items():
        print(f"{name:9s} render 640x480: {r['median']:.1f} ms median, {r['p90']:.1f} ms p90")
    print(f"MuJoCo / kinematic: {res['mujoco_over_kinematic']:.2f}x")
    print(f"MuJoCo physics: {physics:.0f} steps/s (median of 5 x 5000 steps)")


if __name__ == "__main__":
    main()
