"""ROS 2 bags written by hbvs: topics, types and counts as rosbags reads them; message contents
and the pose convention; output checks; a bag that survives a failed run; a missing rosbags."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.control.base import Command, Status
from hbvs.core.errors import ConfigError, InputError
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.record import bag as bagmod
from hbvs.record.bag import BagWriter, check_bag_output, pose_message
from hbvs.record.runlog import read_log
from hbvs.robot.ros2_convert import camera_from_info, image_to_array
from hbvs.runtime.step import RunInfo, Step
from hbvs.sim.run import simulate
from hbvs.sources.bag_msgs import heading_quaternion, quaternion_heading, require_rosbags

from ..bags import CAMERA, bag_types, read_bag

TOPICS = ("/camera/image_raw", "/camera/camera_info", "/cmd_vel", "/hbvs/estimated_pose")


def _sim(tmp_path, fidelity, duration):
    cfg = resolve_config(overrides={"fidelity": fidelity, "loop": {"duration_s": duration}})
    writer = BagWriter(tmp_path / "bag")
    summary = simulate(cfg, tmp_path / "run", figures=False, observers=[writer])
    return summary, read_log(tmp_path / "run" / "log.csv"), tmp_path / "bag"


@pytest.mark.slow
def test_an_image_fidelity_bag_reads_back_with_its_types_and_counts(tmp_path):
    summary, log, bag = _sim(tmp_path, "image", 0.35)
    steps = summary["iterations"]
    valid = sum(v == "1" and x != "" for v, x in zip(log["valid"], log["x_over_d"], strict=True))
    assert steps == 4 and valid >= 1
    assert bag_types(bag) == {
        "/camera/image_raw": ("sensor_msgs/msg/Image", steps),
        "/camera/camera_info": ("sensor_msgs/msg/CameraInfo", steps),
        "/cmd_vel": ("geometry_msgs/msg/Twist", steps),
        "/hbvs/estimated_pose": ("geometry_msgs/msg/PoseStamped", valid),
        "/hbvs/true_pose": ("geometry_msgs/msg/PoseStamped", steps),
    }
    msgs = read_bag(bag)
    ns, image = msgs["/camera/image_raw"][0]
    assert ns == 0 and image.header.stamp.sec == 0 and image.encoding == "mono8"
    assert (image.height, image.width, image.step) == (480, 640, 640)
    assert [n for n, _ in msgs["/cmd_vel"]] == [round(k * 1e8) for k in range(steps)]  # 10 Hz
    v = [m.linear.x for _, m in msgs["/cmd_vel"]]
    w = [m.angular.z for _, m in msgs["/cmd_vel"]]
    assert v == pytest.approx([float(x) for x in log["v_cmd"]], rel=1e-9)
    assert w == pytest.approx([float(x) for x in log["w_cmd"]], rel=1e-9)
    assert any(x != 0 for x in v)  # the robot was driven
    truth = [m.pose for _, m in msgs["/hbvs/true_pose"]]
    assert [p.position.x for p in truth] == pytest.approx([float(x) for x in log["x_m"]])
    assert [p.position.z for p in truth] == pytest.approx([float(z) for z in log["z_m"]])
    phi = [
        math.degrees(quaternion_heading(p.orientation.x, p.orientation.y, 0, p.orientation.w))
        for p in truth
    ]
    assert phi == pytest.approx([float(a) for a in log["phi_deg"]])
    assert msgs["/hbvs/true_pose"][0][1].header.frame_id == "target_optical_frame"


def test_the_estimated_pose_is_the_scaled_pose_times_the_wall_estimate(tmp_path):
    _, log, bag = _sim(tmp_path, "points", 1.0)
    d_hat = resolve_config().controller.wall_distance_estimate_m
    rows = [k for k, v in enumerate(log["valid"]) if v == "1" and log["x_over_d"][k] != ""]
    poses = [m.pose for _, m in read_bag(bag)["/hbvs/estimated_pose"]]
    assert len(poses) == len(rows) == 11
    assert [p.position.x for p in poses] == pytest.approx(
        [float(log["x_over_d"][k]) * d_hat for k in rows]
    )
    assert [p.position.z for p in poses] == pytest.approx(
        [float(log["z_over_d"][k]) * d_hat for k in rows]
    )


def test_points_and_model_fidelity_bags_have_no_images_and_the_rest(tmp_path):
    for fidelity in ("points", "model"):
        summary, _, bag = _sim(tmp_path / fidelity, fidelity, 0.5)
        types = bag_types(bag)
        assert "/camera/image_raw" not in types
        for topic in (*TOPICS[1:3], "/hbvs/true_pose"):
            assert types[topic][1] == summary["iterations"], (fidelity, topic)


def test_poses_are_in_the_target_frame_with_a_left_turn_negative_about_y():
    msg = pose_message(Pose.from_degrees(0.12, -0.40, 20.0), 7)
    p, q = msg.pose.position, msg.pose.orientation
    assert (p.x, p.y, p.z) == (0.12, 0.0, -0.40) and msg.header.frame_id == "target_optical_frame"
    # the camera's optical axis (its z) in the target frame is the direction of motion (4.3)
    r = np.array([q.x, q.y, q.z])
    axis = np.array([0.0, 0.0, 1.0])
    rotated = axis + 2 * q.w * np.cross(r, axis) + 2 * np.cross(r, np.cross(r, axis))
    phi = math.radians(20.0)
    assert rotated == pytest.approx([-math.sin(phi), 0.0, math.cos(phi)])
    for deg in (-179.0, -90.0, -1.0, 0.0, 30.0, 179.5):
        assert math.degrees(quaternion_heading(*heading_quaternion(math.radians(deg)))) == (
            pytest.approx(deg)
        )


def test_images_and_camera_info_are_written_as_they_are():
    rng = np.random.default_rng(3)
    grey = rng.integers(0, 256, (5, 7), dtype=np.uint8)
    bgr = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    g, c = bagmod.image_message(grey, 0), bagmod.image_message(bgr, 0)
    assert (g.encoding, g.step, c.encoding, c.step) == ("mono8", 7, "bgr8", 21)
    assert np.array_equal(image_to_array(g), grey) and np.array_equal(image_to_array(c), bgr)
    cam = CAMERA
    back = camera_from_info(bagmod.info_message(cam, 0))
    assert (back.width, back.height) == (cam.width, cam.height)
    assert np.array_equal(back.K, cam.K) and np.allclose(back.dist[:5], cam.dist[:5])


def _view(k, t):
    m = Measurement.invalid(t, "no frame")
    return Step(k, t, m, Command(0.01, 0.0, Status.RUNNING), (0.01, 0.0), (0.01, 0.0))


def test_a_robot_run_is_stamped_by_the_wall_clock_and_has_no_true_pose(tmp_path):
    import time

    writer = BagWriter(tmp_path / "bag")
    before = time.time_ns()
    writer.start(RunInfo(resolve_config(), CAMERA, None, simulated=False))
    for k in range(3):
        writer.step(_view(k, 0.1 * k))
    writer.close()
    writer.close()  # a second close does nothing
    msgs = read_bag(tmp_path / "bag")
    assert "/hbvs/true_pose" not in bag_types(tmp_path / "bag")
    stamps = [ns for ns, _ in msgs["/cmd_vel"]]
    assert stamps[0] >= before and stamps[2] - stamps[0] == 200_000_000
    assert msgs["/camera/camera_info"][1][1].header.stamp.sec == stamps[1] // 10**9


def test_a_bag_is_finished_when_the_run_fails(tmp_path):
    class Breaks:
        def start(self, run):
            pass

        def step(self, view):
            if view.k == 2:
                raise RuntimeError("broke")

        def close(self):
            pass

    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 3.0}})
    with pytest.raises(RuntimeError, match="broke"):
        simulate(cfg, None, figures=False, observers=[BagWriter(tmp_path / "bag"), Breaks()])
    assert bag_types(tmp_path / "bag")["/cmd_vel"] == ("geometry_msgs/msg/Twist", 3)


def test_a_write_that_fails_is_one_line(tmp_path, monkeypatch):
    writer = BagWriter(tmp_path / "bag")
    writer.start(RunInfo(resolve_config(), CAMERA, None, simulated=True))

    def full(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writer._writer, "write", full)
    with pytest.raises(InputError, match=r"cannot write the ROS 2 bag .*No space left"):
        writer.step(_view(0, 0.0))
    monkeypatch.undo()
    writer.close()


def test_bag_outputs_are_checked_before_any_work(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    (tmp_path / "file").write_text("x")
    (tmp_path / "empty").mkdir()
    (tmp_path / "frames").mkdir()
    cases = {
        tmp_path / "full": "not empty",
        tmp_path / "file": "not a folder",
        tmp_path / "b.mcap": "a ROS 2 bag is a folder",
        tmp_path / "nowhere" / "deeper" / "bag": None,  # folders above are created
        tmp_path / "frames" / "bag": "inside the folder",
    }
    for path, problem in cases.items():
        if problem is None:
            assert check_bag_output(path) == path
            continue
        with pytest.raises(ConfigError, match=problem):
            check_bag_output(path, folders=[tmp_path / "frames"])
    assert check_bag_output(tmp_path / "empty") == tmp_path / "empty"
    writer = BagWriter(tmp_path / "empty")  # an empty folder is written into
    writer.start(RunInfo(resolve_config(), CAMERA, None, simulated=True))
    writer.close()
    assert (tmp_path / "empty" / "metadata.yaml").is_file()


def test_without_rosbags_a_bag_is_one_line_naming_the_extra(monkeypatch):
    for name in ("rosbags", "rosbags.highlevel", "rosbags.rosbag2"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(
        ConfigError, match=r"--bag needs the rosbags package: pip install 'hbvs\[bags\]'"
    ):
        require_rosbags("--bag")
