"""A simulated ROS 2 robot with a camera, for the closed-loop tests (runs in the ROS 2 venv).

A unicycle at a start pose in front of the default scene's wall (or in the route arena); it
drives at the last command received on the command topic (``Twist`` or ``TwistStamped``), and
stops when none arrived for ``--cmd-timeout`` seconds, as robot drivers do. It publishes the
camera's view from its pose as ``Image`` (any encoding hbvs reads) or ``CompressedImage`` (JPEG,
PNG), with ``CameraInfo`` under the same stamp. On SIGTERM or SIGINT it writes what it saw to
``--out`` (JSON): the final pose, every command received (with its ``time.monotonic()``, the
clock every process on the machine shares), the frames published, when the camera died.

With ``--lockstep DT`` the robot is synchronous instead, so that a loaded machine cannot spoil
the loop: each command moves it for exactly DT seconds and is followed by a frame of the new
view (and a frame goes out whenever none went out for a while, so a lost frame does not stall
the loop). Without it, the robot moves in real time at the last command held, and frames go
out at ``--fps`` on the wall clock whatever the subscriber does (as a camera driver's do).

``--odom TOPIC`` publishes the robot's true pose as ``nav_msgs/Odometry`` at 20 Hz (ROS's axes:
``x`` the arena's ``z``, ``y`` minus its ``x``), as a robot driver's wheel odometry.
``--teleop SECONDS:V:W,...`` drives the robot as a teleop does, from a node of its own: once
``hbvs_listen`` subscribes to the command or odometry topic, it publishes each ``Twist`` of the
script on the command topic at 10 Hz for its seconds, then zero for a second, then nothing.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import rclpy
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from hbvs.config import resolve_config
from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle
from hbvs.robot.ros2_convert import array_to_image_fields, info_fields
from hbvs.sim.arena import arena_scene
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects

COMPRESSED = {"jpeg": ".jpg", "png": ".png"}


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--start", required=True, help="X,Z,PHI_DEG")
    p.add_argument("--cmd-topic", default="/cmd_vel")
    p.add_argument("--stamped", action="store_true", help="take TwistStamped commands")
    p.add_argument("--image-topic", default="/image_raw")
    p.add_argument("--info-topic", default="/camera_info")
    p.add_argument("--encoding", default="rgb8", help="an Image encoding, or jpeg / png")
    p.add_argument("--format", default=None, help="CompressedImage format field")
    p.add_argument("--info", choices=["calibrated", "uncalibrated", "none"], default="calibrated")
    p.add_argument("--fps", type=float, default=15.0)
    p.add_argument("--config", type=Path, default=None, help="an hbvs config (camera, scene)")
    p.add_argument("--cmd-timeout", type=float, default=1.0)
    p.add_argument(
        "--camera-dies", type=float, default=None, metavar="S", help="S s after it first moves"
    )
    p.add_argument("--best-effort", action="store_true", help="publish images best effort")
    p.add_argument("--lockstep", type=float, default=None, metavar="DT", help="synchronous")
    p.add_argument(
        "--scene",
        choices=["wall", "arena"],
        default="wall",
        help="the default scene's wall, or the route arena (start in its frame)",
    )
    p.add_argument("--odom", default=None, metavar="TOPIC", help="publish odometry on it")
    p.add_argument("--teleop", default=None, metavar="S:V:W,...", help="a teleop's script")
    p.add_argument("--ready", type=Path, required=True, help="written at the first frame")
    p.add_argument("--driving", type=Path, help="written at the first non-zero command")
    p.add_argument("--out", type=Path, required=True)
    return p.parse_args()


class SimRobot:
    """The unicycle, its camera and its ROS 2 interface."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        cfg = resolve_config(args.config)
        self.camera = build_camera(cfg)
        scene = arena_scene(cfg.route.arena) if args.scene == "arena" else build_scene(cfg).scene
        self.renderer = Renderer(
            scene,
            self.camera,
            SensorEffects(noise_std=2.0),
            np.random.default_rng(7),
        )
        x, z, phi = (float(v) for v in args.start.split(","))
        self.pose = Pose.from_degrees(x, z, phi)
        self.node = rclpy.create_node("sim_robot")
        reliable = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.compressed = args.encoding in COMPRESSED
        kind = CompressedImage if self.compressed else Image
        image_qos = qos_profile_sensor_data if args.best_effort else reliable
        self.image_pub = self.node.create_publisher(kind, args.image_topic, image_qos)
        self.info_pub = self.node.create_publisher(CameraInfo, args.info_topic, reliable)
        cmd_type = TwistStamped if args.stamped else Twist
        self.node.create_subscription(cmd_type, args.cmd_topic, self.on_cmd, 10)
        self.commands: list[list[float]] = []
        self.cmd = (0.0, 0.0)
        self.t0 = time.monotonic()
        self.last_cmd_t = -1e9
        self.frames = 0
        self.frame_due = True
        self.driving_t: float | None = None
        self.camera_died: float | None = None
        self.odom_pub = None
        if args.odom:
            from nav_msgs.msg import Odometry

            self.odom_pub = self.node.create_publisher(Odometry, args.odom, 10)
        self.teleop = Teleop(args) if args.teleop else None

    def on_cmd(self, msg) -> None:
        twist = msg.twist if self.args.stamped else msg
        self.cmd = (twist.linear.x, twist.angular.z)
        self.last_cmd_t = time.monotonic()
        self.commands.append([self.last_cmd_t, *self.cmd])
        if self.args.lockstep:
            self.pose = integrate_unicycle(self.pose, *self.cmd, self.args.lockstep)
            self.frame_due = True
        if self.cmd != (0.0, 0.0) and self.driving_t is None:
            self.driving_t = self.last_cmd_t
            if self.args.driving:
                self.args.driving.write_text("driving")

    def held(self, now: float) -> tuple[float, float]:
        return self.cmd if now - self.last_cmd_t <= self.args.cmd_timeout else (0.0, 0.0)

    def info_message(self, stamp) -> CameraInfo:
        msg = CameraInfo()
        msg.header.stamp = stamp
        msg.header.frame_id = "camera_optical_frame"
        for key, value in info_fields(self.camera).items():
            setattr(msg, key, value)
        if self.args.info == "uncalibrated":
            msg.k = [0.0] * 9
        return msg

    def image_message(self, stamp):
        image = self.renderer.render(self.pose)
        if self.compressed:
            ok, data = cv2.imencode(COMPRESSED[self.args.encoding], cv2.merge([image] * 3))
            assert ok
            msg = CompressedImage()
            msg.format = self.args.format if self.args.format is not None else self.args.encoding
            msg.data = data.tobytes()
        else:
            msg = Image()
            for key, value in array_to_image_fields(image, self.args.encoding).items():
                setattr(msg, key, value)
        msg.header.stamp = stamp
        msg.header.frame_id = "camera_optical_frame"
        return msg

    def publish_frame(self) -> None:
        stamp = self.node.get_clock().now().to_msg()
        self.image_pub.publish(self.image_message(stamp))
        if self.args.info != "none":
            self.info_pub.publish(self.info_message(stamp))
        self.frames += 1

    def publish_odometry(self) -> None:
        from nav_msgs.msg import Odometry

        msg = Odometry()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.pose.pose.position.x, msg.pose.pose.position.y = self.pose.z, -self.pose.x
        msg.pose.pose.orientation.z = float(np.sin(self.pose.phi / 2))
        msg.pose.pose.orientation.w = float(np.cos(self.pose.phi / 2))
        v, w = self.held(time.monotonic())
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(v), float(w)
        self.odom_pub.publish(msg)

    def run(self, stop: threading.Event) -> None:
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(self.node)
        if self.teleop is not None:
            executor.add_node(self.teleop.node)
        last = time.monotonic()
        next_frame = next_odom = last
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.002)
            now = time.monotonic()
            if not self.args.lockstep:
                v, w = self.held(now)
                self.pose = integrate_unicycle(self.pose, v, w, now - last)
            last = now
            if self.odom_pub is not None and now >= next_odom:
                self.publish_odometry()
                next_odom = now + 0.05
            if self.teleop is not None:
                self.teleop.tick(now)
            dies = self.args.camera_dies
            camera_alive = dies is None or self.driving_t is None or now - self.driving_t < dies
            if not camera_alive and self.camera_died is None:
                self.camera_died = now
            if (now >= next_frame or self.frame_due) and camera_alive:
                self.publish_frame()
                self.frame_due = False
                next_frame = now + (0.3 if self.args.lockstep else 1.0 / self.args.fps)
                if not self.args.ready.exists():
                    self.args.ready.write_text("ready")
        end = time.monotonic() + 0.3  # the last commands still in flight
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)

    def report(self) -> dict:
        return {
            "final": [self.pose.x, self.pose.z, self.pose.phi],
            "commands": self.commands,
            "frames": self.frames,
            "camera_died": self.camera_died,
            "teleop": self.teleop.report() if self.teleop is not None else None,
        }


class Teleop:
    """A teleop in its own node: a script of ``(seconds, v, w)`` published at 10 Hz once
    hbvs listens (see the module docstring)."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.script = [tuple(float(a) for a in seg.split(":")) for seg in args.teleop.split(",")]
        self.script.append((1.0, 0.0, 0.0))
        self.topics = [args.cmd_topic] + ([args.odom] if args.odom else [])
        self.node = rclpy.create_node("teleop")
        self.pub = self.node.create_publisher(Twist, args.cmd_topic, 10)
        self.started: float | None = None
        self.ended: float | None = None
        self.next = 0.0
        self.published: list[list[float]] = []

    def listening(self) -> bool:
        return any(
            s.node_name == "hbvs_listen"
            for topic in self.topics
            for s in self.node.get_subscriptions_info_by_topic(topic)
        )

    def tick(self, now: float) -> None:
        if self.ended is not None or now < self.next:
            return
        if self.started is None:
            if not self.listening():
                self.next = now + 0.1
                return
            self.started = now + 1.0  # hbvs's loop starts after its camera opens
        elapsed = now - self.started
        if elapsed < 0:
            return
        for seconds, v, w in self.script:
            if elapsed < seconds:
                msg = Twist()
                msg.linear.x, msg.angular.z = v, w
                self.pub.publish(msg)
                self.published.append([now, v, w])
                self.next = now + 0.1
                return
            elapsed -= seconds
        self.ended = now

    def report(self) -> dict:
        return {"started": self.started, "ended": self.ended, "published": self.published}


def main() -> None:
    args = parse()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    robot = SimRobot(args)
    try:
        robot.run(stop)
    finally:
        args.out.write_text(json.dumps(robot.report()))
        robot.node.destroy_node()
        if robot.teleop is not None:
            robot.teleop.node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
