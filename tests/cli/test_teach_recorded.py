"""hbvs teach --from: a route taught from a recorded drive (a ROS 2 bag with odometry or
commands, a frame folder with a log), its keys placed where the robot was; bad recordings one
line and exit 1."""

from __future__ import annotations

import csv
import json
import math

import cv2
import numpy as np
import pytest

from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose
from hbvs.record.bag import image_message, info_message
from hbvs.route.folder import read_route
from hbvs.route.geometry import compose
from hbvs.sim.arena import arena_scene
from hbvs.sim.build import build_camera
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sources import bag_msgs as msgs

from ..bags import odometry_msg, twist_stamped_msg, write_bag
from ..support import one_line_error

#: The arena pose the drive starts from, and the odometry frame's pose of that start (ROS axes).
START = Pose(0.1, -0.7, 0.2)
ODOM_START = (2.0, -1.0, 0.7)
RATE_HZ = 5.0
#: The turn on the spot at the drive's end (a route may end turning).
TURN = math.radians(20.0)


def drive(turn: float = TURN) -> list[tuple[float, Pose, float, float]]:
    """A drive in the route's frame: 0.35 m straight at 0.05 m/s, then ``turn`` left on the
    spot in 1.6 s; ``(t, pose, v, w)`` at 5 Hz, the command carried out from then on."""
    dt, w = 1.0 / RATE_HZ, turn / 1.6
    straight = [(k * dt, Pose(0.0, 0.01 * k, 0.0), 0.05, 0.0) for k in range(35)]
    turning = (
        [(7.0 + k * dt, Pose(0.0, 0.35, w * dt * k), 0.0, w) for k in range(8)] if turn else []
    )
    end = 8.6 if turn else 7.0
    return [*straight, *turning, (end, Pose(0.0, 0.35, turn), 0.0, 0.0)]


def ros_pose(q: Pose) -> tuple[float, float, float]:
    """A route-frame pose as the odometry frame has it (x forward, y left)."""
    x0, y0, yaw0 = ODOM_START
    forward, left = q.z, -q.x
    c, s = math.cos(yaw0), math.sin(yaw0)
    return x0 + c * forward - s * left, y0 + s * forward + c * left, yaw0 + q.phi


def render(frames):
    """The camera's views of a drive from the arena pose START, with the camera."""
    config = resolve_config()
    camera = build_camera(config)
    renderer = Renderer(
        arena_scene(config.route.arena),
        camera,
        SensorEffects(noise_std=2.0),
        np.random.default_rng(3),
    )
    return camera, [(t, q, v, w, renderer.render(compose(START, q))) for t, q, v, w in frames]


@pytest.fixture(scope="module")
def views():
    return render(drive())


def make_bag(path, views, motion="odometry"):
    camera, frames = views
    t0 = 1_700_000_000_000_000_000  # a wall-clock stamp, as a robot's bag has
    out = []
    for t, q, v, w, image in frames:
        ns = t0 + round(t * 1e9)
        out.append(("/camera/image_raw", msgs.IMAGE, ns, image_message(image, ns)))
        out.append(("/camera/camera_info", msgs.CAMERA_INFO, ns, info_message(camera, ns)))
        if motion == "odometry":  # at twice the frame rate, half a period off the frames
            for half in (0.0, 0.5):
                odo_ns = ns + round(half / RATE_HZ * 1e9)
                pose = Pose(q.x, q.z + v * half / RATE_HZ, q.phi + w * half / RATE_HZ)
                out.append(
                    (
                        "/odom",
                        "nav_msgs/msg/Odometry",
                        odo_ns,
                        odometry_msg(odo_ns, *ros_pose(pose)),
                    )
                )
        else:
            out.append(
                ("/cmd_vel", "geometry_msgs/msg/TwistStamped", ns, twist_stamped_msg(ns, v, w))
            )
    return write_bag(path, out)


def check_route(folder, frames):
    route = read_route(folder)
    end = frames[-1][1]
    x, z, phi = route.path[-1]
    assert (x, z) == pytest.approx((end.x, end.z), abs=1e-3)
    assert phi == pytest.approx(TURN, abs=0.003)  # a left turn is positive
    assert route.length_m == pytest.approx(0.35, abs=2e-3)
    assert len(route.keys) >= 4 and all(k.planes for k in route.keys)
    for key in route.keys:  # each key where its frame was taken
        t = min(frames, key=lambda f: math.dist((f[1].x, f[1].z), (key.pose.x, key.pose.z)))
        assert math.dist((t[1].x, t[1].z), (key.pose.x, key.pose.z)) < 1e-3
    plane = route.keys[0].planes[0]  # the front wall, straight ahead of the start
    assert 1.0 / np.linalg.norm(plane) == pytest.approx(1.7 / math.cos(START.phi), rel=0.1)
    return route


@pytest.mark.slow
@pytest.mark.parametrize("motion", ["odometry", "commands"])
def test_a_bag_teaches_a_route_placed_by_its_odometry_or_commands(views, tmp_path, capsys, motion):
    bag = make_bag(tmp_path / "drive", views, motion)
    out = tmp_path / "route"
    assert main(["teach", "--from", str(bag), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    topic = "/odom" if motion == "odometry" else "/cmd_vel"
    assert summary["motion"] == f"{motion} on {topic}" and summary["frames"] == len(views[1])
    check_route(out, views[1])
    assert (out / "route.png").is_file() and (out / "config.toml").is_file()


@pytest.mark.slow
def test_a_frame_folder_teaches_with_the_log_of_its_commands(views, tmp_path, capsys):
    camera, frames = views
    folder = tmp_path / "frames"
    folder.mkdir()
    with (
        (folder / "timestamps.csv").open("w", newline="") as f,
        (tmp_path / "log.csv").open("w", newline="") as g,
    ):
        stamps, log = csv.writer(f), csv.writer(g)
        stamps.writerow(["file", "t_s"])
        log.writerow(["step", "t_s", "v", "w"])
        for k, (t, _, v, w, image) in enumerate(frames):
            cv2.imwrite(str(folder / f"frame_{k:06d}.png"), image)
            stamps.writerow([f"frame_{k:06d}.png", f"{t:.6f}"])
            log.writerow([k, f"{t:.6f}", v, w])
    calibration = save_camera(camera, tmp_path / "camera.yaml")
    out = tmp_path / "route"
    argv = ["teach", "--from", str(folder), "--calibration", str(calibration)]
    assert main([*argv, "--odometry", str(tmp_path / "log.csv"), "--out", str(out)]) == 0
    check_route(out, frames)


def test_bad_recordings_are_one_line_and_exit_1(views, tmp_path, capsys):
    bag = make_bag(tmp_path / "drive", views)
    images_only = write_bag(
        tmp_path / "still",
        [("/camera/image_raw", msgs.IMAGE, 0, image_message(views[1][0][4], 0))],
    )
    cases = [
        (["--from", str(tmp_path / "nothing")], "no such bag or frame folder"),
        (["--from", str(images_only)], "records no odometry"),
        (["--from", str(bag), "--odom-topic", "/wheels"], "has no topic /wheels"),
        (["--from", str(bag), "--cmd-topic", "/odom"], "carries nav_msgs/msg/Odometry"),
    ]
    for extra, match in cases:
        assert main(["teach", *extra, "--out", str(tmp_path / "r")]) == 1, extra
        assert match in one_line_error(capsys), extra
        assert not (tmp_path / "r").exists()
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), views[1][0][4])
    (folder / "timestamps.csv").write_text("file,t_s\na.png,0.0\n")
    (tmp_path / "log.csv").write_text("t_s,speed\n0,0\n")
    cal = save_camera(views[0], tmp_path / "camera.yaml")
    argv = ["teach", "--from", str(folder), "--calibration", str(cal), "--out", str(tmp_path / "r")]
    assert main([*argv, "--odometry", str(tmp_path / "log.csv")]) == 1
    assert "no column v, w" in one_line_error(capsys)
    with pytest.raises(SystemExit) as exited:
        main(argv)  # no --odometry for a folder
    assert exited.value.code == 2 and "--odometry" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exited:
        main(["teach", "--from", str(bag), "--shape", "l"])
    assert exited.value.code == 2 and "leave out --shape" in capsys.readouterr().err


@pytest.mark.slow
def test_a_route_taught_from_a_bag_is_repeated_by_a_robot(tmp_path, capsys):
    """The bag's route, repeated in real time by a simulated e-puck through an MJPEG camera in
    the arena it was recorded in: the robot ends stopped at the last key's pose."""
    from hbvs.robot.epuck_sim import SimulatedEpuck
    from hbvs.route.geometry import relative_pose
    from hbvs.sim.stream import MjpegServer

    bag = make_bag(tmp_path / "drive", render(drive(turn=0.0)))
    route = tmp_path / "route"
    assert main(["teach", "--from", str(bag), "--no-figures", "--out", str(route)]) == 0
    capsys.readouterr()
    config = resolve_config()
    renderer = Renderer(
        arena_scene(config.route.arena),
        build_camera(config),
        SensorEffects(noise_std=2.0),
        np.random.default_rng(5),
    )
    with (
        SimulatedEpuck(start=START) as robot,
        MjpegServer(lambda: renderer.render(robot.pose), fps=25) as cam,
    ):
        argv = ["repeat", str(route), "--robot", f"epuck:{robot.port}", "--camera", cam.url]
        code = main([*argv, "--rate", "5", "--out", str(tmp_path / "run"), "--json"])
        final = robot.pose
        assert robot.speed == (0, 0)
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    with (tmp_path / "run" / "log.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["ms_features"]]
    # a full registration (homing) outlasts the period here: the latency the controller is
    # told counts it (else it steers on images older than it thinks and swings about)
    assert rows and all(
        float(r["latency_ms"]) >= float(r["ms_features"]) + float(r["ms_matching"]) for r in rows
    )
    last = read_route(route).keys[-1].pose  # in the route's frame: the start's
    error = relative_pose(compose(START, last), final)
    assert math.hypot(error.x, error.z) < 0.01 and abs(math.degrees(error.phi)) < 0.5


def test_more_bad_recordings_and_options_of_another_way_are_refused(views, tmp_path, capsys):
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), views[1][0][4])  # no timestamps.csv
    cal = save_camera(views[0], tmp_path / "camera.yaml")
    log = tmp_path / "log.csv"
    log.write_text("t_s,v,w\n0,1e9,0\n")
    out = ["--out", str(tmp_path / "r")]
    for argv, match in [
        (
            ["--from", str(folder), "--calibration", str(cal), "--odometry", str(log)],
            "no timestamps",
        ),
        (["--from", str(cal)], "is a file but not a bag"),
    ]:
        assert main(["teach", *argv, *out]) == 1, argv
        assert match in one_line_error(capsys)
    (folder / "timestamps.csv").write_text("file,t_s\na.png,0.0\n")
    argv = ["teach", "--from", str(folder), "--calibration", str(cal), "--odometry", str(log)]
    assert main([*argv, *out]) == 1
    assert "is no robot's" in one_line_error(capsys)
    points_bag = tmp_path / "pb"
    argv = ["teach", "--fidelity", "points", "--shape", "straight", "--no-figures", "--bag"]
    assert main([*argv, str(points_bag), "--out", str(tmp_path / "pr")]) == 0
    capsys.readouterr()
    assert main(["teach", "--from", str(points_bag), *out]) == 1
    assert "has no image topic" in one_line_error(capsys)
    assert not (tmp_path / "r").exists()
    for argv, match in [
        (["--shape", "l", "--odometry", str(log)], "for teaching from a recording"),
        (["--shape", "l", "--calibration", str(cal)], "--calibration is for teaching on a robot"),
        (["--from", str(points_bag), "--fidelity", "image"], "--fidelity is for simulation"),
        (["--robot", "dry-run", "--camera", "0", "--shape", "l"], "--shape is for simulation"),
    ]:
        with pytest.raises(SystemExit) as exited:
            main(["teach", *argv, *out])
        assert exited.value.code == 2 and match in capsys.readouterr().err, argv
