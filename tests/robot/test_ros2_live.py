"""hbvs against real ROS 2: rclpy nodes over loopback in a private network namespace.

A simulated robot node (``tests/ros2/sim_robot_node.py``) renders its camera's view, publishes
it with CameraInfo and drives a unicycle from ``cmd_vel``; ``hbvs run`` homes it with no
``--calibration`` (camera_info gives it). Both run with the ROS 2 test environment's Python
(``tests/ros2/rosenv.py``: ``HBVS_ROS_PYTHON``, or built once into a cache), inside
``unshare -n`` (``-rn`` when not root) with only ``lo`` up, so no traffic leaves the machine.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.camera import Camera
from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects

from ..ros2.rosenv import ros_python as find_ros_python
from ..support import ROOT

RUNNER = ROOT / "tests" / "ros2" / "netns_run.py"
START = "0.12,-0.40,20"
#: Homing runs use the synchronous robot (one loop period per command: 1 / 5 Hz).
LOCKSTEP = ["--lockstep", "0.2"]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def ros_python():
    return find_ros_python()


def unshare() -> list[str]:
    if shutil.which("unshare") is None:
        pytest.fail("the ROS 2 tests need unshare (util-linux) for a private network namespace")
    return ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]


def closed_loop(ros_python, tmp_path, node, hbvs, interrupt=None, env=None) -> dict:
    """Run the node and ``hbvs`` in a fresh network namespace (``interrupt``: a signal to send
    hbvs once the robot drives; ``env``: variables for both); what they did."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    spec = {"dir": str(tmp_path), "node": node, "hbvs": hbvs, "interrupt": interrupt is not None}
    spec["env"] = env or {}
    if interrupt is not None:
        spec["signal"] = int(interrupt)
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    env = environ = {
        **os.environ,
        "PYTHONPATH": str(ROOT / "src"),
        "ROS_LOG_DIR": str(tmp_path / "ros_log"),
        "PYTHONUNBUFFERED": "1",
    }
    for name in ("PYTHONHOME", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "VIRTUAL_ENV"):
        env.pop(name, None)
    env.pop("FASTDDS_BUILTIN_TRANSPORTS", None)  # the middleware's default unless a test says
    cmd = [*unshare(), str(ros_python), str(RUNNER), str(tmp_path / "spec.json")]
    res = subprocess.run(cmd, capture_output=True, text=True, env=environ, timeout=400)
    assert res.returncode == 0, res.stdout + res.stderr
    out = json.loads(res.stdout)
    assert out["node"] is not None, out["node_stderr"]
    return out


def hbvs_run(world_dir, out_dir, *extra) -> list[str]:
    return [
        "run",
        "--target",
        str(world_dir / "target.png"),
        "--rate",
        "5",
        "--duration",
        "90",
        "--out",
        str(out_dir),
        "--json",
        *extra,
    ]


def assert_stopped_after(commands, moment) -> None:
    """The robot drove before ``moment`` (monotonic seconds, the clock all processes share) and
    the last command, received after it, is zero."""
    assert moment is not None
    before = [c for c in commands if c[0] < moment]
    after = [c for c in commands if c[0] >= moment]
    assert any(v != 0.0 for _, v, _ in before), commands  # it was driving
    assert after and after[-1][1:] == [0.0, 0.0], (moment, commands[-5:])


def assert_homed_and_stopped(out) -> dict:
    assert out["code"] == 0, out["stderr"]
    summary = json.loads(out["stdout"])
    assert summary["stop_reason"] == "converged"
    x, z, phi = out["node"]["final"]
    assert math.hypot(x, z) <= 0.01, out["node"]["final"]
    assert abs(math.degrees(phi)) <= 0.5, out["node"]["final"]
    commands = out["node"]["commands"]
    assert any(v != 0.0 for _, v, _ in commands)  # it did drive
    assert commands[-1][1:] == [0.0, 0.0]  # and the last command stopped it
    assert len(commands) >= summary["iterations"]  # one command per loop step at least
    return summary


def test_hbvs_homes_a_ros2_robot_from_raw_images_and_camera_info(ros_python, world, tmp_path):
    d, _ = world
    node = ["--start", START, "--encoding", "rgb8", *LOCKSTEP]  # /image_raw, /camera_info
    hbvs = hbvs_run(d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    out = closed_loop(ros_python, tmp_path, node, hbvs)
    assert_homed_and_stopped(out)
    assert "calibration" not in out["stderr"]  # camera_info's is used, without a word


def test_hbvs_homes_the_epuck_ros2_setup_from_jpeg(ros_python, world, tmp_path):
    """The Pi-puck's epuck_ros2 topics: JPEG CompressedImage, format "jpeg"."""
    d, _ = world
    node = ["--start", START, "--encoding", "jpeg", "--image-topic", "/image_raw/compressed"]
    node += LOCKSTEP
    hbvs = hbvs_run(
        d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2", "--ros2-preset", "epuck_ros2"
    )
    assert_homed_and_stopped(closed_loop(ros_python, tmp_path, node, hbvs))


def test_hbvs_homes_the_webots_setup_bgra8_twist_stamped_in_a_namespace(
    ros_python, world, tmp_path
):
    """webots_ros2_epuck's topics under a namespace: bgra8 images, TwistStamped commands (what
    its diff-drive controller takes from Jazzy on)."""
    d, _ = world
    node = [
        "--start",
        START,
        "--encoding",
        "bgra8",
        "--image-topic",
        "/epuck/camera/image_color",
        "--info-topic",
        "/epuck/camera/camera_info",
        "--cmd-topic",
        "/epuck/cmd_vel",
        "--stamped",
        *LOCKSTEP,
    ]
    extra = ["--robot", "ros2", "--camera", "ros2", "--ros2-preset", "webots_epuck"]
    hbvs = hbvs_run(d, tmp_path / "run", *extra, "--ros2-namespace", "epuck")
    assert_homed_and_stopped(closed_loop(ros_python, tmp_path, node, hbvs))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_leaves_a_zero_twist_last(ros_python, world, tmp_path, signum):
    """Ctrl-C, or ``kill`` (as ROS launch and systemd stop processes)."""
    d, _ = world
    node = ["--start", START, "--encoding", "mono8", "--best-effort"]  # sensor-data QoS
    hbvs = hbvs_run(d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    out = closed_loop(ros_python, tmp_path, node, hbvs, interrupt=signum)
    assert out["code"] != 0, out["stderr"]
    assert "Traceback" not in out["stderr"]
    assert_stopped_after(out["node"]["commands"], out["interrupted"])


def test_a_lost_camera_ends_the_run_stopped_and_a_calibration_mismatch_warns_once(
    ros_python, world, tmp_path
):
    """The camera stops 2 s after the robot starts moving: ``camera lost``, zero Twist last.
    Then a calibration file that differs from camera_info: it is used, with one warning line."""
    d, renderer = world
    K = renderer.camera.K.copy()
    K[0, 0] *= 1.05  # fx 5 % off
    wrong = save_camera(Camera(640, 480, K), tmp_path / "wrong.yaml")
    node = ["--start", START, "--encoding", "bgr8", "--camera-dies", "2"]
    hbvs = hbvs_run(d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    hbvs += ["--calibration", str(d / "camera.yaml")]
    out = closed_loop(ros_python, tmp_path, node, hbvs)
    summary = json.loads(out["stdout"])
    assert out["code"] != 0 and summary["stop_reason"] == "camera lost", out["stderr"]
    assert_stopped_after(out["node"]["commands"], out["node"]["camera_died"])
    assert "calibration" not in out["stderr"]  # the right calibration: no warning

    hbvs = hbvs_run(d, tmp_path / "run-b", "--robot", "ros2", "--camera", "ros2")
    hbvs += ["--calibration", str(wrong)]
    out = closed_loop(ros_python, tmp_path / "b", node, hbvs)
    warnings = [line for line in out["stderr"].splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "differs from camera_info" in warnings[0], out["stderr"]


def test_no_camera_info_and_no_calibration_is_one_line(ros_python, world, tmp_path):
    d, _ = world
    node = ["--start", START, "--encoding", "rgb8", "--info", "none"]
    hbvs = hbvs_run(d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    out = closed_loop(ros_python, tmp_path, node, [*hbvs, "--ros2-wait", "3"])
    assert out["code"] == 1
    lines = out["stderr"].strip().splitlines()
    assert len(lines) == 1 and "no camera_info on /camera_info within 3 s" in lines[0], lines
    assert out["node"]["commands"] == []  # nothing was ever sent


def test_the_ros_environment_is_separate_from_hbvs(ros_python):
    """rclpy lives in the ROS 2 test environment only, never among hbvs's dependencies."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    listed = meta["dependencies"] + [
        r for reqs in meta["optional-dependencies"].values() for r in reqs
    ]
    assert not [r for r in listed if r.lower().startswith(("ros-", "rclpy"))]
    res = subprocess.run(
        [str(ros_python), "-c", "import sys, rclpy, sensor_msgs.msg; print(sys.prefix)"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    assert Path(res.stdout.strip()) != Path(sys.prefix)


# Real time, as deployed: the camera publishes at 10 Hz on the wall clock, best effort (the
# sensor-data QoS), whatever hbvs does; the robot moves at the command it holds.
REALTIME = ["--start", START, "--encoding", "bgra8", "--best-effort", "--fps", "10"]


def test_a_best_effort_640x480_camera_homes_in_real_time_over_large_data(
    ros_python, world, tmp_path
):
    """640x480 bgra8 (1.2 MB a frame) best effort: with Fast DDS's LARGE_DATA transports on
    both sides the frames arrive and the robot homes."""
    d, _ = world
    hbvs = hbvs_run(d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    env = {"FASTDDS_BUILTIN_TRANSPORTS": "LARGE_DATA"}
    out = closed_loop(ros_python, tmp_path, REALTIME, hbvs, env=env)
    summary = assert_homed_and_stopped(out)
    frames = summary["camera_frames"]
    assert frames["received"] >= 0.5 * frames["published"] > 0, frames


def test_hbvs_repeats_a_route_in_real_time_over_best_effort_large_data(ros_python, tmp_path):
    """An L route taught in simulation, repeated by a ROS 2 robot in the arena as deployed: its
    camera's frames (640x480, 10 Hz on the wall clock, best effort over Fast DDS's LARGE_DATA
    transports) and camera_info over DDS, Twist commands back; the robot passes every key, ends
    at the last one, stopped, and the frames were counted (published against received)."""
    from hbvs.cli import main
    from hbvs.core.geometry import Pose
    from hbvs.route.folder import read_route
    from hbvs.route.geometry import relative_pose

    route = tmp_path / "route"
    assert main(["teach", "--shape", "l", "--no-figures", "--out", str(route)]) == 0
    taught = read_route(route)
    x, z, phi = taught.path_truth[0]
    node = ["--start", f"{x},{z},{math.degrees(phi)}", "--scene", "arena", "--encoding", "mono8"]
    node += ["--best-effort", "--fps", "10"]
    hbvs = ["repeat", str(route), "--robot", "ros2", "--camera", "ros2", "--rate", "5"]
    hbvs += ["--json", "--out", str(tmp_path / "run")]
    env = {"FASTDDS_BUILTIN_TRANSPORTS": "LARGE_DATA"}
    out = closed_loop(ros_python, tmp_path / "loop", node, hbvs, env=env)
    assert out["code"] == 0, out["stderr"]
    summary = json.loads(out["stdout"])
    assert summary["stop_reason"] == "converged", summary["message"]
    assert summary["key_switches"] >= len(taught.keys) - 2
    final = relative_pose(taught.keys[-1].truth, Pose(*out["node"]["final"]))
    assert math.hypot(final.x, final.z) <= 0.01 and abs(math.degrees(final.phi)) <= 0.5, final
    assert out["node"]["commands"][-1][1:] == [0.0, 0.0]  # the last command stopped it
    assert "calibration" not in out["stderr"]  # the route's calibration is camera_info's
    frames = summary["camera_frames"]
    assert frames["received"] >= 0.5 * frames["published"] > 0, frames


#: A teleop driving the shipped L in the arena (0.5 m, a quarter turn left on 0.2 m, 0.4 m) at
#: 10 cm/s: seconds, v (m/s), w (rad/s) of each Twist it holds.
TELEOP_L = "5:0.1:0,3.1416:0.1:0.5,4:0.1:0"
ARENA_L_START = "0,-0.7,0"


def teach_by_listening(ros_python, tmp_path, odometry: bool) -> tuple[dict, Path]:
    """hbvs teach --listen while the node's teleop drives the L; what happened, the route."""
    node = ["--start", ARENA_L_START, "--scene", "arena", "--encoding", "mono8", "--fps", "10"]
    node += ["--teleop", TELEOP_L] + (["--odom", "/odom"] if odometry else [])
    route = tmp_path / "route"
    hbvs = ["teach", "--robot", "ros2", "--camera", "ros2", "--listen", "--still", "2"]
    hbvs += ["--rate", "5", "--no-figures", "--json", "--out", str(route)]
    hbvs += ["--listen-odom", "/odom"] if odometry else []
    return closed_loop(ros_python, tmp_path / "teach", node, hbvs), route


@pytest.mark.parametrize("odometry", [False, True], ids=["commands", "odometry"])
def test_a_route_is_taught_by_listening_to_a_ros2_teleop(ros_python, tmp_path, odometry):
    """A teleop drives the robot along the L; hbvs hears its commands (or the robot's
    odometry), commands nothing, takes the keys, ends once the robot stood still 2 s; the
    route's odometry is where the robot went. (Such a route is repeated as any other: the
    repeats above; at 4c28772 this test also repeated it, to 0.0 mm of where the teleop left
    the robot.)"""
    from hbvs.route.folder import read_route
    from hbvs.route.geometry import relative_pose

    out, route = teach_by_listening(ros_python, tmp_path, odometry)
    assert out["code"] == 0, out["stderr"]
    summary = json.loads(out["stdout"])
    assert summary["stop_reason"] == "converged", summary["message"]
    assert "standing still for 2 s" in summary["message"]
    teleop = out["node"]["teleop"]
    assert teleop["ended"] is not None  # the whole script was driven before the end
    # hbvs commanded nothing: every moving command the robot got is one the teleop sent
    moving = [c for c in out["node"]["commands"] if c[1:] != [0.0, 0.0]]
    assert len(moving) == sum(1 for c in teleop["published"] if c[1:] != [0.0, 0.0])
    assert out["node"]["commands"][-1][1:] == [0.0, 0.0]
    taught = read_route(route)
    assert len(taught.keys) >= 5 and taught.source["listened"]["motion"] == (
        "odometry" if odometry else "commands"
    )
    # the route's odometry against the robot's true motion since the route's first frame
    start = Pose.from_degrees(*(float(a) for a in ARENA_L_START.split(",")))
    true_end = relative_pose(start, Pose(*out["node"]["final"]))
    x, z, phi = taught.path[-1]
    assert math.hypot(x - true_end.x, z - true_end.z) <= 0.03, (taught.path[-1], true_end)
    assert abs(math.degrees(phi - true_end.phi)) <= 3.0, (taught.path[-1], true_end)
    assert math.hypot(true_end.x, true_end.z) > 0.6  # the L's end: 0.9 m of path away


#: The e-puck's 160x120 camera and the settings that home with it.
SMALL = ROOT / "examples" / "epuck2_wifi.toml"


@pytest.fixture(scope="module")
def small_world(tmp_path_factory):
    """The default scene seen by the e-puck's 160x120 camera: the target image."""
    d = tmp_path_factory.mktemp("small")
    cfg = resolve_config(SMALL)
    renderer = Renderer(
        build_scene(cfg).scene,
        build_camera(cfg),
        SensorEffects(noise_std=2.0),
        np.random.default_rng(0),
    )
    cv2.imwrite(str(d / "target.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
    return d


def test_a_best_effort_160x120_camera_homes_in_real_time_over_the_default_transport(
    ros_python, small_world, tmp_path
):
    """The e-puck's image size (77 kB in bgra8) best effort over the default transport."""
    node = [*REALTIME, "--config", str(SMALL)]
    hbvs = hbvs_run(small_world, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    hbvs += ["--config", str(SMALL)]
    summary = assert_homed_and_stopped(closed_loop(ros_python, tmp_path, node, hbvs))
    frames = summary["camera_frames"]
    assert frames["received"] >= 0.5 * frames["published"] > 0, frames


def test_a_best_effort_640x480_camera_over_the_default_transport_ends_with_the_diagnosis(
    ros_python, world, tmp_path
):
    """Over the default transport most 1.2 MB frames are lost (UDP fragments overflow the
    socket buffer): hbvs stops the robot and says so, with the remedy, in one line."""
    d, _ = world
    hbvs = hbvs_run(d, tmp_path / "run", "--robot", "ros2", "--camera", "ros2")
    out = closed_loop(ros_python, tmp_path, REALTIME, hbvs)
    summary = json.loads(out["stdout"])
    assert out["code"] == 1 and summary["stop_reason"] == "camera lost", out["stderr"]
    lines = out["stderr"].strip().splitlines()
    assert len(lines) == 1, lines
    assert "frames published on /image_raw" in lines[0], lines
    assert "% lost" in lines[0] and "FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA" in lines[0], lines
    assert summary["robot_stop"] == "confirmed" or summary["robot_stop"] == "sent", summary
    # the loss is judged over the last seconds (the line says how many); over the whole run
    # more may have arrived (CI once: 40 received, 25 lost), so the totals only show a loss
    frames = summary["camera_frames"]
    assert frames["lost"] > 0 and frames["published"] > frames["received"], frames
    commands = out["node"]["commands"]
    assert not commands or commands[-1][1:] == [0.0, 0.0], commands[-3:]
