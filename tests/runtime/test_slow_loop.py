"""Hardware in the loop on a slow machine: the loop gets 2 Hz and half-second-old images."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.control.factory import make_controller
from hbvs.core.camera_files import load_camera
from hbvs.core.geometry import Pose
from hbvs.core.imageio import read_image
from hbvs.record.driver import CameraSensor, run_session
from hbvs.record.runlog import read_log
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.epuck import EpuckDrive, EpuckLink
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.sim.stream import MjpegServer
from hbvs.sources.camera import LatestFrame, VideoCaptureSource
from hbvs.vision.tracking import make_estimator


class Sleepy:
    """An estimator on a busy machine: each frame takes 300-600 ms more (seeded)."""

    def __init__(self, inner, low=0.3, high=0.6, seed=0):
        self.inner, self.rng, self.low, self.high = inner, np.random.default_rng(seed), low, high
        self.camera, self.target_image = inner.camera, inner.target_image

    def estimate(self, image, t=0.0):
        time.sleep(self.rng.uniform(self.low, self.high))
        return self.inner.estimate(image, t)


def _session(world, tmp_path, config, sleepy):
    d, renderer = world
    camera = load_camera(d / "camera.yaml")
    estimator = sleepy(make_estimator(read_image(d / "target.png"), camera, config.vision))
    controller = make_controller(config.controller, camera, config.robot.resolution())
    start = Pose.from_degrees(0.12, -0.40, 20)
    with (
        SimulatedEpuck(start=start) as robot,
        MjpegServer(lambda: renderer.render(robot.pose), fps=25) as cam,
    ):
        link = EpuckLink(robot.port, "binary")
        source = LatestFrame(VideoCaptureSource(cam.url))
        try:
            summary = run_session(
                config,
                CameraSensor(source, estimator),
                controller,
                EpuckDrive(link, DiffDrive()),
                tmp_path,
                realtime=True,
                figures=False,
            )
        finally:
            source.close()
            link.close()
        return summary, robot.pose, robot.speed


@pytest.mark.slow
def test_a_loop_at_2_hz_with_half_second_old_images_homes_without_shaking(tmp_path, world):
    config = resolve_config(overrides={"loop": {"rate_hz": 5.0, "duration_s": 240.0}})
    summary, final, speed = _session(world, tmp_path, config, Sleepy)
    assert speed == (0, 0)
    assert summary["stop_reason"] == "converged", summary["message"]
    assert math.hypot(final.x, final.z) <= 0.01 and abs(math.degrees(final.phi)) <= 0.5
    assert summary["achieved_rate_hz"] < 2.6  # the sleep, not the configured 5 Hz, set the pace
    assert 0.3 <= summary["latency_median_s"] <= 1.2
    w = np.array(read_log(tmp_path / "log.csv")["w"], float)[-40:]
    signs = np.sign(w[np.abs(w) > 1e-6])
    assert np.sum(np.diff(signs) != 0) <= 6


@pytest.mark.slow
def test_a_loop_below_the_minimum_rate_stops_the_robot_and_says_so(tmp_path, world):
    config = resolve_config(overrides={"loop": {"rate_hz": 10.0, "min_rate_hz": 4.0}})
    summary, _, speed = _session(world, tmp_path, config, lambda e: Sleepy(e, low=0.4, high=0.45))
    assert summary["stop_reason"] == "too slow" and "below the minimum 4 Hz" in summary["message"]
    assert speed == (0, 0)


@pytest.mark.slow
def test_sift_on_every_frame_of_a_busy_machine_reaches_the_target(tmp_path, world):
    # the case: [vision] frontend = "features" at about 2 Hz with 0.6 s old images ended
    # "time limit" 1.8 mm away after 60 s (the settles counted in frames, the corrective moves
    # ended on deadlines a late frame overshot); measured alone it now converges after about
    # 50 s; 150 s leave room for a machine busier than the sleeps alone make it (a CI run beside
    # other jobs measured 1.2 Hz with 0.86 s old images and had not converged at 90 s)
    config = resolve_config(
        overrides={"vision": {"frontend": "features"}, "loop": {"duration_s": 150}}
    )
    summary, final, speed = _session(world, tmp_path, config, Sleepy)
    assert speed == (0, 0)
    assert summary["stop_reason"] == "converged", summary["message"]
    assert math.hypot(final.x, final.z) <= 0.005 and abs(math.degrees(final.phi)) <= 0.3
    assert summary["achieved_rate_hz"] < 2.6


@pytest.mark.slow
def test_at_camera_rate_on_the_serial_e_puck_it_homes_quickly(tmp_path, world):
    # --rate 30 with the tracking front end, in real time on the e-puck simulator over its
    # serial protocol and an MJPEG camera at 25 fps: whatever rate the machine gives, it homes
    config = resolve_config(overrides={"loop": {"rate_hz": 30.0}})
    summary, final, speed = _session(world, tmp_path, config, lambda e: e)
    assert speed == (0, 0)
    assert summary["stop_reason"] == "converged", summary["message"]
    assert math.hypot(final.x, final.z) <= 0.002 and abs(math.degrees(final.phi)) <= 0.2
    w = np.array(read_log(tmp_path / "log.csv")["w"], float)[-40:]
    signs = np.sign(w[np.abs(w) > 1e-6])
    assert np.sum(np.diff(signs) != 0) <= 6  # no shaking at the faster rate
