"""hbvs teach on a robot driven by hand: keys typed into the terminal drive the simulated
e-puck (its firmware on a pty), an MJPEG camera shows the arena from its pose, the frames
become the route's keys; the route is then repeated by the same robot, by its images."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.control.base import Status
from hbvs.control.keyboard import KeyboardDriver
from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.route.folder import read_route
from hbvs.sim.arena import arena_scene
from hbvs.sim.build import build_camera
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.stream import MjpegServer

from ..support import one_line_error


def test_each_key_sets_the_command_it_names_until_the_next():
    typed = iter(["w", "", "a", "+", "j", "x", " ", "zq"])
    driver = KeyboardDriver(lambda: next(typed), 0.05, 1.0)
    m = Measurement.invalid(0.0, "teaching")
    commands = [driver.update(m) for _ in range(8)]
    assert [(c.v, c.w) for c in commands[:3]] == [(0.05, 0.0), (0.05, 0.0), (0.05, 0.5)]
    assert (commands[3].v, commands[3].w) == pytest.approx((0.0625, 0.625))  # faster
    assert (commands[4].v, commands[4].w) == pytest.approx((0.0, 1.25))  # on the spot
    assert commands[5].v == pytest.approx(-0.0625) and commands[6].v == 0.0
    assert commands[6].status is Status.RUNNING  # standing by hand is no loss of the target
    assert commands[7].status is Status.CONVERGED and driver.summary_state()["keys_pressed"] == 8


def test_teaching_by_hand_needs_a_terminal(tmp_path, capsys):
    code = main(["teach", "--robot", "dry-run", "--camera", "0", "--out", str(tmp_path / "r")])
    assert code == 1 and "not one: run it in a terminal" in one_line_error(capsys)
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_a_route_driven_by_hand_is_repeated_by_its_images(tmp_path, capsys):
    config = resolve_config()
    camera = build_camera(config)
    save_camera(camera, tmp_path / "camera.yaml")
    renderer = Renderer(
        arena_scene(config.route.arena),
        camera,
        SensorEffects(noise_std=2.0),
        np.random.default_rng(2),
    )
    start = Pose(0.0, -0.7, 0.0)
    route = tmp_path / "route"
    with (
        SimulatedEpuck(start=start) as robot,
        MjpegServer(lambda: renderer.render(robot.pose), fps=25) as cam,
    ):
        master, slave = os.openpty()
        args = [
            sys.executable,
            "-m",
            "hbvs",
            "teach",
            "--robot",
            f"epuck:{robot.port}",
            "--protocol",
            "binary",
            "--camera",
            cam.url,
            "--calibration",
            str(tmp_path / "camera.yaml"),
            "--rate",
            "5",
            "--out",
            str(route),
            "--json",
        ]
        proc = subprocess.Popen(args, stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        os.close(slave)
        try:
            # the link and the camera come up: wait for the loop's first steps (a loaded
            # machine takes longer), so that every key drives for its whole time
            log, end = route / "log.csv", time.monotonic() + 60.0
            while time.monotonic() < end and proc.poll() is None:
                if log.is_file() and len(log.read_bytes().splitlines()) >= 3:
                    break
                time.sleep(0.1)
            for key, hold in (("w", 5.0), ("a", 3.0), ("w", 3.0), ("q", 0.0)):
                os.write(master, key.encode())
                time.sleep(hold)
            out, err = proc.communicate(timeout=60)
        finally:
            proc.kill()
            os.close(master)
        assert proc.returncode == 0, err.decode()
        assert robot.speed == (0, 0)
        taught = json.loads(out)
        # 11 s of keys at the teaching speed drive about 0.45 m; a machine busy with other jobs
        # delays the loop's first steps and the keys' effect (0.37 m measured beside a study)
        assert taught["keys"] >= 4 and taught["length_m"] > 0.3
        end = robot.pose
        keys = read_route(route).keys
        assert keys[0].reason == "start" and keys[-1].reason == "end"
        # back to the start, and the route again, by its images
        robot.place(start)
        capsys.readouterr()
        code = main(
            [
                "repeat",
                str(route),
                "--robot",
                f"epuck:{robot.port}",
                "--protocol",
                "binary",
                "--camera",
                cam.url,
                "--rate",
                "5",
                "--out",
                str(tmp_path / "run"),
                "--json",
            ]
        )
        final = robot.pose
        assert robot.speed == (0, 0)
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    assert math.hypot(final.x - end.x, final.z - end.z) < 0.01
    assert abs(math.degrees(final.phi - end.phi)) < 0.5


def test_teaching_says_once_that_the_camera_is_slower_than_the_loop():
    import warnings

    from hbvs.cli.teach_robot import LiveFrames
    from hbvs.core.camera import Camera
    from hbvs.core.errors import HbvsWarning

    from ..runtime.test_sensor import TalliedSource

    source = TalliedSource(np.zeros((8, 8), np.uint8), 3.0)
    frames = LiveFrames(source, Camera.from_fov(8, 8, 60.0), loop_hz=10.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for t in range(3):
            assert frames.sense(float(t)).image.shape == (8, 8)
    said = [str(w.message) for w in caught if issubclass(w.category, HbvsWarning)]
    assert len(said) == 1 and "slower than the loop's 10 Hz" in said[0] and frames.frames == 3


def test_listening_places_each_frame_by_the_motion_heard_and_leaves_out_the_first():
    from hbvs.cli.teach_robot import HeardTeacher
    from hbvs.route.heard import HeardMotion

    class Seen:
        def __init__(self):
            self.seen = []

        def see(self, step, odometry=None):
            self.seen.append((step, odometry))

    now = [0.0]
    heard, teacher = HeardMotion("commands"), Seen()
    listening = HeardTeacher(teacher, heard, clock=lambda: now[0])
    listening.step("before anything was heard")
    heard.command(0.5, 0.1, 0.0)
    now[0] = 0.5
    listening.step("first")
    now[0] = 1.0
    listening.step("second")
    assert [s for s, _ in teacher.seen] == ["first", "second"]
    assert teacher.seen[0][1] == Pose(0.0, 0.0, 0.0)
    assert teacher.seen[1][1].z == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("extra", "said"),
    [
        (["--still", "3"], "--still is for teaching by listening: add --listen"),
        (["--listen-odom", "/odom"], "--listen-odom is for teaching by listening"),
        (["--listen"], "--listen teaches on a ROS 2 robot"),
        (["--listen", "--robot", "dry-run", "--camera", "0"], "--listen hears a ROS 2 robot"),
        (["--listen", "--robot", "ros2", "--camera", "0", "--still", "0"], "--still"),
    ],
)
def test_listening_options_are_checked_before_anything_opens(tmp_path, capsys, extra, said):
    with pytest.raises(SystemExit) as exc:
        main(["teach", *extra, "--out", str(tmp_path / "r")])
    assert exc.value.code == 2 and said in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_listened_topic_that_is_no_ros2_name_is_refused_before_the_robot(tmp_path, capsys):
    args = ["teach", "--listen", "--robot", "ros2", "--camera", "0", "--listen-odom", "bad name"]
    assert main([*args, "--out", str(tmp_path / "r")]) == 1
    assert "topic 'bad name' is not a ROS 2 name" in one_line_error(capsys)
    assert not (tmp_path / "r").exists()
