"""hbvs run against the simulated e-puck2 over WiFi: its own 160x120 camera, in real time."""

from __future__ import annotations

import json
import math
import time

import cv2
import numpy as np
import pytest

from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose
from hbvs.record.runlog import read_log
from hbvs.robot.epuck import decode_rgb565
from hbvs.robot.epuck2_packets import decode_command
from hbvs.robot.epuck2_sim import SimulatedEpuck2
from hbvs.robot.epuck_sim import rgb565_bytes
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects

from ..support import ROOT

#: The e-puck2 WiFi example: 160x120 camera, its field of view, the settings that home there.
CONFIG = ROOT / "examples" / "epuck2_wifi.toml"


@pytest.mark.slow
def test_run_homes_a_simulated_epuck2_with_its_wifi_camera(tmp_path, capsys):
    """The simulated e-puck2 renders 160x120 frames from its pose and streams them with its
    sensors over TCP; ``hbvs run --camera epuck`` homes it and leaves it stopped."""
    cfg = resolve_config(CONFIG)
    camera = build_camera(cfg)
    assert (camera.width, camera.height) == (160, 120)
    rng = np.random.default_rng(0)
    renderer = Renderer(build_scene(cfg).scene, camera, SensorEffects(noise_std=2.0), rng)
    # the target as the robot's camera delivers it: in colour, through RGB565
    grey = renderer.render(Pose(0.0, 0.0, 0.0))
    target = decode_rgb565(rgb565_bytes(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)), 160, 120)
    cv2.imwrite(str(tmp_path / "target.png"), target)
    save_camera(camera, tmp_path / "camera.yaml")
    start = Pose.from_degrees(0.12, -0.40, 20)
    with SimulatedEpuck2(start=start, camera=renderer.render, period_s=0.05) as robot:
        code = main(
            [
                "run",
                "--camera",
                "epuck",
                "--robot",
                f"epuck2:{robot.address}",
                "--target",
                str(tmp_path / "target.png"),
                "--calibration",
                str(tmp_path / "camera.yaml"),
                "--config",
                str(CONFIG),
                "--rate",
                "10",
                "--duration",
                "120",
                "--out",
                str(tmp_path / "run"),
                "--json",
            ]
        )
        final = robot.pose
        end = time.monotonic() + 2.0
        while robot.received[-1][1][1] != 0 and time.monotonic() < end:
            time.sleep(0.01)  # the close's packet (streams off) is the last
        last = decode_command(robot.received[-1][1])
        assert (last.left, last.right) == (0, 0) and robot.speed == (0, 0)
        assert robot.sent_counts[1] > 20  # it streamed camera frames
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    assert summary["stop_reason"] == "converged"
    assert math.hypot(final.x, final.z) <= 0.01
    assert abs(math.degrees(final.phi)) <= 0.5
    assert len(read_log(tmp_path / "run" / "log.csv")["step"]) == summary["iterations"]
