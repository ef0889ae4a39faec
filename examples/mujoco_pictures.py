"""Pictures of the MuJoCo world: the scene from above and behind the robot, and the robot's
camera at the target and at the report's start beside the kinematic renderer's view.

    python examples/mujoco_pictures.py OUT_DIR [CONFIG.toml]

Needs ``pip install "hbvs[mujoco]"``; writes ``mujoco_scene.png`` and ``mujoco_views.png``.
"""

import sys
from pathlib import Path

import cv2
import numpy as np

from hbvs.config import resolve_config
from hbvs.core.geometry import Pose
from hbvs.sim.build import build_camera, build_physics, build_scene, make_wall
from hbvs.sim.mujoco_world import MujocoRenderer
from hbvs.sim.render import Renderer
from hbvs.sim.world import World

out = Path(sys.argv[1])
default_config = Path(__file__).with_name("mujoco_world.toml")
config_file = Path(sys.argv[2]) if len(sys.argv) > 2 else default_config
config = resolve_config(config_file, {"world": {"engine": "mujoco"}})
world = World(build_camera(config), make_wall(config.scene), config.start.pose())
mujoco_view = MujocoRenderer(build_physics(config, world), world.camera)
plain = resolve_config(overrides={"world": {"engine": "mujoco"}})
kinematic_view = Renderer(build_scene(plain).scene, world.camera)
out.mkdir(parents=True, exist_ok=True)
cv2.imwrite(str(out / "mujoco_scene.png"), cv2.cvtColor(mujoco_view.picture(), cv2.COLOR_RGB2BGR))
rows = []
for pose in (Pose(0.0, 0.0, 0.0), world.start):
    pair = [kinematic_view.render(pose), mujoco_view.render(pose)]
    small = [cv2.resize(img, (480, 360), interpolation=cv2.INTER_AREA) for img in pair]
    rows.append(np.hstack(small))
cv2.imwrite(str(out / "mujoco_views.png"), np.vstack(rows))
print(f"wrote {out / 'mujoco_scene.png'} and {out / 'mujoco_views.png'}")
