"""Drive your own loop with the HomingController API (here a rendered camera and a unicycle).

Run: ``python examples/own_loop.py``
"""

import math
import tempfile
from pathlib import Path

import cv2

from hbvs import HomingController
from hbvs.config import resolve_config
from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer

config = resolve_config()
camera = build_camera(config)
renderer = Renderer(build_scene(config).scene, camera)  # stands in for your camera
folder = Path(tempfile.mkdtemp())
cv2.imwrite(str(folder / "target.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
save_camera(camera, folder / "camera.yaml")

ctl = HomingController(folder / "target.png", folder / "camera.yaml")
pose, dt = Pose.from_degrees(0.10, -0.45, 15), 0.1  # stands in for your robot
for k in range(600):
    cmd = ctl.update(renderer.render(pose), k * dt)
    if cmd.status.terminal:
        break
    pose = integrate_unicycle(pose, cmd.v, cmd.w, dt)
print(f"{cmd.status.value} after {k * dt:.1f} s: {cmd.message}")
print(
    f"final pose {pose.x * 1000:.1f} mm, {pose.z * 1000:.1f} mm, {math.degrees(pose.phi):.2f} deg"
)
