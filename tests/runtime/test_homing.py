"""The library API: HomingController in a user's own loop."""

from __future__ import annotations

import numpy as np

from hbvs.core.geometry import Pose


def test_library_api_example(world):
    from hbvs import HomingController, Status

    d, renderer = world
    ctl = HomingController(d / "target.png", d / "camera.yaml")
    view = renderer.render(Pose.from_degrees(0.12, -0.40, 20))
    # the first sighting is confirmed over a few frames, standing still; then it drives
    cmds = [ctl.update(view, 0.1 * k) for k in range(4)]
    assert cmds[0].status is Status.RUNNING and cmds[0].v == 0.0 and "confirm" in cmds[0].message
    assert cmds[-1].status is Status.RUNNING and cmds[-1].v > 0
    assert ctl.measurement.valid
    blank = ctl.update(np.zeros((480, 640), np.uint8), 0.5)
    assert blank.status is Status.HOLD and "texture" in blank.message
