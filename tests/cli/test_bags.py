"""ROS 2 bags on the command line: simulate --bag, replay BAG (the same estimates and commands),
run --bag, a calibration that disagrees with camera_info, and one line per bad bag or option."""

from __future__ import annotations

import json
import math

import pytest

from hbvs.cli import EXIT_NOT_REACHED, main
from hbvs.config import resolve_config
from hbvs.record.runlog import read_log

from ..bags import bag_types, frames, image_bag, read_bag

#: The log columns a replay must reproduce: the estimates and the commands.
SAME = (
    "H_13",
    "H_33",
    "e_cx",
    "e_tx",
    "psi_deg",
    "x_over_d",
    "z_over_d",
    "inliers",
    "v_cmd",
    "w_cmd",
)


@pytest.mark.slow
def test_a_simulated_bag_replays_to_the_same_estimates_and_commands(tmp_path, capsys):
    run, rec, bag = tmp_path / "sim", tmp_path / "rec", tmp_path / "bag"
    sim = ["simulate", "--duration", "1.5", "--bag", str(bag), "--record", str(rec)]
    assert main([*sim, "--out", str(run), "--no-figures"]) == EXIT_NOT_REACHED
    capsys.readouterr()
    code = main(
        [
            "replay",
            str(bag),  # the calibration comes from the bag's camera_info
            "--target",
            str(rec / "target.png"),
            "--config",
            str(run / "config.toml"),
            "--out",
            str(tmp_path / "replay"),
            "--json",
        ]
    )
    out = capsys.readouterr()
    assert code == EXIT_NOT_REACHED and "warning" not in out.err
    summary = json.loads(out.out)
    assert summary["stop_reason"] == "time limit" and summary["frames"] == 16
    a, b = read_log(run / "log.csv"), read_log(tmp_path / "replay" / "log.csv")
    assert len(a["step"]) == len(b["step"]) == 16
    for key in SAME:
        assert a[key] == b[key], key
    assert sum(x != "" for x in b["x_over_d"]) >= 10  # there were estimates to compare
    # the bag's own commands and estimates are the log's
    msgs = read_bag(bag)
    twist = [m for _, m in msgs["/cmd_vel"]]
    assert [t.linear.x for t in twist] == pytest.approx([float(v) for v in a["v_cmd"]], rel=1e-9)
    assert [t.angular.z for t in twist] == pytest.approx([float(w) for w in a["w_cmd"]], rel=1e-9)
    d_hat = resolve_config(run / "config.toml").controller.wall_distance_estimate_m
    valid = [k for k, v in enumerate(a["valid"]) if v == "1" and a["x_over_d"][k] != ""]
    est = [m.pose.position.x for _, m in msgs["/hbvs/estimated_pose"]]
    assert est == pytest.approx([float(a["x_over_d"][k]) * d_hat for k in valid])
    same = main(
        [
            "replay",
            str(bag / "bag.mcap"),
            "--target",
            str(rec / "target.png"),
            "--config",
            str(run / "config.toml"),
            "--out",
            str(tmp_path / "file"),
            "--json",
        ]
    )
    assert same == EXIT_NOT_REACHED  # the .mcap file alone replays the same
    assert read_log(tmp_path / "file" / "log.csv")["v_cmd"] == a["v_cmd"]


@pytest.fixture
def recording(tmp_path):
    """Three rendered frames of the report's start as a sqlite3 bag of PNG CompressedImages with
    camera_info, and as a frame folder; the target image and the calibration."""
    import cv2

    from hbvs.core.camera_files import save_camera
    from hbvs.core.geometry import Pose
    from hbvs.record.frames import FrameRecorder

    from ..scenes import CAMERA, image

    images = [image("wall", Pose.from_degrees(0.12, -0.40, 20 - k)) for k in range(3)]
    rec = FrameRecorder(tmp_path / "frames")
    for k, img in enumerate(images):
        rec.write(0.1 * k, img)
    rec.close()
    cv2.imwrite(str(tmp_path / "target.png"), image("wall", Pose(0.0, 0.0, 0.0)))
    save_camera(CAMERA, tmp_path / "camera.yaml")
    _bag_of(tmp_path / "bag", images, CAMERA)
    return tmp_path


def _bag_of(path, images, camera):
    from hbvs.sources import bag_msgs as msgs

    from ..bags import compressed_msg, info_msg, write_bag

    out = []
    for k, img in enumerate(images):
        ns = k * 100_000_000
        out.append(
            ("/cam/image_raw/compressed", msgs.COMPRESSED_IMAGE, ns, compressed_msg(img, ns, "png"))
        )
        out.append(("/cam/camera_info", msgs.CAMERA_INFO, ns, info_msg(camera, ns)))
    write_bag(path, out, "sqlite3")


def _replay(rec, src, out, *extra):
    return main(
        [
            "replay",
            str(src),
            "--target",
            str(rec / "target.png"),
            "--out",
            str(rec / out),
            "--json",
            *extra,
        ]
    )


@pytest.mark.slow
def test_a_sqlite3_bag_of_compressed_images_replays_like_its_frame_folder(recording, capsys):
    assert _replay(recording, recording / "bag", "bag_out") == EXIT_NOT_REACHED
    s = json.loads(capsys.readouterr().out)
    assert s["stop_reason"] == "end of frames" and s["frames"] == 3
    assert (
        _replay(
            recording,
            recording / "frames",
            "folder_out",
            "--calibration",
            str(recording / "camera.yaml"),
        )
        == EXIT_NOT_REACHED
    )
    capsys.readouterr()
    a = read_log(recording / "bag_out" / "log.csv")
    b = read_log(recording / "folder_out" / "log.csv")
    for key in SAME:
        assert a[key] == b[key], key
    assert all(x != "" for x in a["x_over_d"])


@pytest.mark.slow
def test_a_calibration_that_disagrees_with_camera_info_is_used_and_reported(recording, capsys):
    from hbvs.core.camera import Camera
    from hbvs.core.camera_files import save_camera

    save_camera(Camera.from_fov(640, 480, 50.0), recording / "other.yaml")
    code = _replay(
        recording, recording / "bag", "out", "--calibration", str(recording / "other.yaml")
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_NOT_REACHED
    assert len(err) == 1 and err[0].startswith("warning: the calibration")
    assert "differs from camera_info on /cam/camera_info" in err[0] and "fx" in err[0]


def test_bad_bags_and_options_are_one_line_before_any_work(recording, capsys):
    (recording / "cut.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(100))
    cases = [
        ([str(recording / "bag"), "--image-topic", "/nope"], 1, "has no topic /nope"),
        ([str(recording / "bag"), "--image-topic", "/cam/camera_info"], 1, "not sensor_msgs/Image"),
        ([str(recording / "bag"), "--camera-info-topic", "/nope"], 1, "has no topic /nope"),
        ([str(recording / "cut.mcap")], 1, "cannot read the ROS 2 bag"),
        (
            [
                str(recording / "frames"),
                "--image-topic",
                "/x",
                "--calibration",
                str(recording / "camera.yaml"),
            ],
            2,
            "--image-topic and --camera-info-topic are for ROS 2 bags",
        ),
        ([str(recording / "frames")], 2, "required for a frame folder: --calibration"),
        (
            [str(recording / "target.png"), "--calibration", str(recording / "camera.yaml")],
            1,
            "is a file",
        ),
    ]
    for argv, status, problem in cases:
        out = recording / "never"
        full = ["replay", *argv, "--target", str(recording / "target.png"), "--out", str(out)]
        if status == 2:
            with pytest.raises(SystemExit) as caught:
                main(full)
            code = caught.value.code
        else:
            code = main(full)
        err = capsys.readouterr().err.strip()
        assert code == status, argv
        assert "\n" not in err and problem in err and "Traceback" not in err, err
        assert not out.exists()  # refused before the run folder was made


def test_a_bag_without_camera_info_needs_a_calibration(tmp_path, capsys):
    import cv2

    images = frames(2)
    image_bag(tmp_path / "bag", images, info=False)
    cv2.imwrite(str(tmp_path / "t.png"), images[0])
    code = main(
        [
            "replay",
            str(tmp_path / "bag"),
            "--target",
            str(tmp_path / "t.png"),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 1 and "no camera_info on /cam/camera_info" in err and "--calibration" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_frame_that_does_not_decode_ends_the_replay_or_is_skipped(recording, capsys):
    from hbvs.sources import bag_msgs as msgs

    from ..bags import info_msg, write_bag
    from ..scenes import CAMERA

    good = read_bag(recording / "bag")["/cam/image_raw/compressed"]
    broken = msgs.typestore().types[msgs.COMPRESSED_IMAGE](
        header=msgs.header(1, "cam"), format="png", data=good[0][1].data[:100]
    )
    topic = "/cam/image_raw/compressed"
    write_bag(
        recording / "bad",
        [
            (topic, msgs.COMPRESSED_IMAGE, 0, good[0][1]),
            (topic, msgs.COMPRESSED_IMAGE, 1, broken),
            (topic, msgs.COMPRESSED_IMAGE, 2, good[2][1]),
            ("/cam/camera_info", msgs.CAMERA_INFO, 0, info_msg(CAMERA, 0)),
        ],
    )
    assert _replay(recording, recording / "bad", "o1") == 1
    captured = capsys.readouterr()
    assert f"{topic}#1 does not decode" in captured.err and "--skip-bad-frames" in captured.err
    assert json.loads(captured.out)["frames"] == 1
    assert _replay(recording, recording / "bad", "o2", "--skip-bad-frames") == EXIT_NOT_REACHED
    s = json.loads(capsys.readouterr().out)
    assert s["frames"] == 2 and s["frames_skipped"] == [f"{topic}#1"]


@pytest.mark.slow
def test_run_writes_a_bag_of_a_real_run_without_true_pose(recording, capsys):
    code = main(
        [
            "run",
            "--camera",
            str(recording / "frames"),
            "--robot",
            "dry-run",
            "--target",
            str(recording / "target.png"),
            "--calibration",
            str(recording / "camera.yaml"),
            "--bag",
            str(recording / "runbag"),
            "--out",
            str(recording / "run"),
            "--json",
        ]
    )
    assert code == EXIT_NOT_REACHED
    s = json.loads(capsys.readouterr().out)
    types = bag_types(recording / "runbag")
    assert "/hbvs/true_pose" not in types
    assert types["/camera/image_raw"] == ("sensor_msgs/msg/Image", s["frames"]) and s["frames"] == 3
    assert types["/cmd_vel"] == ("geometry_msgs/msg/Twist", s["iterations"])
    assert types["/camera/camera_info"][1] == s["iterations"]
    log = read_log(recording / "run" / "log.csv")
    msgs = read_bag(recording / "runbag")
    assert [m.linear.x for _, m in msgs["/cmd_vel"]] == pytest.approx(
        [float(v) for v in log["v_cmd"]], rel=1e-9
    )
    assert not math.isnan(msgs["/hbvs/estimated_pose"][0][1].pose.position.z)


def test_bag_options_are_checked_before_any_work(tmp_path, capsys, monkeypatch):
    import sys

    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    assert main(["simulate", "--bag", str(tmp_path / "full"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--bag" in err and "not empty" in err
    assert not (tmp_path / "o").exists()
    for name in ("rosbags", "rosbags.highlevel", "rosbags.rosbag2"):
        monkeypatch.setitem(sys.modules, name, None)
    assert main(["simulate", "--bag", str(tmp_path / "b"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert err == "hbvs simulate: error: --bag needs the rosbags package: pip install 'hbvs[bags]'"
    image_bag_path = tmp_path / "x.mcap"
    image_bag_path.write_bytes(b"")
    assert main(["replay", str(image_bag_path), "--target", str(image_bag_path)]) == 1
    assert "pip install 'hbvs[bags]'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists() and not (tmp_path / "b").exists()


def test_a_replayed_bag_that_lost_frames_says_so_once_and_counts_them(tmp_path, capsys):
    import cv2

    from hbvs.core.geometry import Pose

    from ..scenes import CAMERA, image
    from ..sources.test_bag import gappy_bag

    views = [image("wall", Pose.from_degrees(0.12, -0.40, 20 - 0.1 * k)) for k in range(20)]
    gappy_bag(tmp_path / "bag", lambda k: k % 3 != 1, views, CAMERA)
    cv2.imwrite(str(tmp_path / "t.png"), image("wall", Pose(0.0, 0.0, 0.0)))
    argv = ["replay", str(tmp_path / "bag"), "--target", str(tmp_path / "t.png"), "--json"]
    code = main([*argv, "--out", str(tmp_path / "o")])
    out = capsys.readouterr()
    assert code == EXIT_NOT_REACHED, out.err
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: the images on /cam/image_raw miss 6")
    frames_seen = json.loads(out.out)["camera_frames"]
    assert frames_seen["expected"] == 19 and frames_seen["missing"] == 6
    whole = tmp_path / "whole"
    gappy_bag(whole, lambda k: True, views, CAMERA)
    assert main([*argv[:1], str(whole), *argv[2:], "--out", str(tmp_path / "w")]) == 3
    out = capsys.readouterr()
    assert "warning" not in out.err and json.loads(out.out)["camera_frames"]["missing"] == 0


@pytest.mark.slow
def test_a_bag_named_like_a_ros1_bag_replays_as_written(tmp_path, capsys):
    """``--bag out.bag`` makes a rosbag2 folder; ``replay out.bag`` reads it back (the reader
    takes a name ending .bag for a ROS 1 bag)."""
    run, rec, bag = tmp_path / "sim", tmp_path / "rec", tmp_path / "out.bag"
    sim = ["simulate", "--duration", "1", "--bag", str(bag), "--record", str(rec)]
    assert main([*sim, "--out", str(run), "--no-figures"]) == EXIT_NOT_REACHED
    capsys.readouterr()
    replay = ["replay", str(bag), "--target", str(rec / "target.png"), "--json"]
    assert main([*replay, "--out", str(tmp_path / "replay")]) == EXIT_NOT_REACHED
    summary = json.loads(capsys.readouterr().out)
    assert summary["stop_reason"] == "end of frames" and summary["frames"] == 11
