"""ROS 2 bags as an image source: MCAP and sqlite3, folders and single files, raw and compressed
images, frame times, streaming, the calibration from camera_info, and one line per bad bag."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.camera_files import save_camera
from hbvs.core.errors import HbvsWarning, InputError, SourceEnded
from hbvs.sources import bag_msgs as msgs
from hbvs.sources.bag import bag_camera, is_bag
from hbvs.sources.frames import BadFrame

from ..bags import CAMERA, frames, image_bag, image_msg, info_msg, write_bag
from ..support import hbvs_warnings


def _all(source):
    out = []
    while True:
        try:
            out.append(source.read())
        except SourceEnded:
            return out


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
@pytest.mark.parametrize("single_file", [False, True])
def test_mcap_and_sqlite3_bags_give_their_frames_in_order(tmp_path, storage, single_file, open_bag):
    images = frames(4)
    bag = image_bag(tmp_path / "bag", images, storage)
    path = next(bag.glob("*.mcap" if storage == "mcap" else "*.db3")) if single_file else bag
    assert is_bag(path)
    source = open_bag(path)  # the only image topic
    got = _all(source)
    source.close()
    assert source.topic == "/cam/image_raw" and source.count == 4
    assert [t for t, _ in got] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert all(np.array_equal(a, b) for (_, a), b in zip(got, images, strict=True))


def test_rgb8_frames_come_out_bgr(tmp_path, open_bag):
    images = frames(2, colour=True)
    source = open_bag(image_bag(tmp_path / "bag", images, kind="rgb8"))
    assert np.array_equal(source.read()[1], images[0])
    source.close()


@pytest.mark.parametrize("codec", ["png", "jpeg"])
def test_compressed_images_decode(tmp_path, codec, open_bag):
    images = frames(3, colour=True)
    images = [cv2.GaussianBlur(im, (0, 0), 3) for im in images]  # smooth: JPEG-friendly
    source = open_bag(image_bag(tmp_path / "bag", images, kind=codec))
    got = _all(source)
    source.close()
    assert source.topic == "/cam/image_raw/compressed" and len(got) == 3
    for (_, a), b in zip(got, images, strict=True):
        assert a.shape == b.shape
        error = np.abs(a.astype(int) - b).mean()
        assert error == 0 if codec == "png" else error < 3


def test_frame_times_are_header_stamps_and_log_times_when_unstamped(tmp_path, open_bag):
    images = frames(3)
    late = [0, 80_000_000, 190_000_000]  # the recorder received them late, by varying amounts
    messages = [
        ("/img", msgs.IMAGE, 10**9 + k * 10**8 + late[k], image_msg(im, 10**9 + k * 10**8, "mono8"))
        for k, im in enumerate(images)
    ]
    source = open_bag(write_bag(tmp_path / "stamped", messages))
    assert [t for t, _ in _all(source)] == pytest.approx([0.0, 0.1, 0.2])
    unstamped = [(t, m, ns, image_msg(images[0], 0, "mono8")) for t, m, ns, _ in messages]
    source = open_bag(write_bag(tmp_path / "unstamped", unstamped))
    assert [t for t, _ in _all(source)] == pytest.approx([0.0, 0.18, 0.39])


def test_frames_are_streamed_not_read_up_front(tmp_path, monkeypatch, open_bag):
    source = open_bag(image_bag(tmp_path / "bag", frames(40), info=False))
    decoded = []
    real = source._reader.deserialize
    monkeypatch.setattr(
        source._reader, "deserialize", lambda raw, t: decoded.append(t) or real(raw, t)
    )
    source.read()
    source.read()
    assert decoded == [msgs.IMAGE, msgs.IMAGE] and source.count == 40
    source.close()


def test_the_calibration_comes_from_camera_info_unless_a_file_is_given(tmp_path, open_bag):
    source = open_bag(image_bag(tmp_path / "bag", frames(2)))
    assert source.info_topic == "/cam/camera_info"
    cam = bag_camera(None, source)
    assert (cam.width, cam.height) == (64, 48) and np.array_equal(cam.K, CAMERA.K)
    other = Camera.from_fov(64, 48, 40.0)
    save_camera(other, tmp_path / "other.yaml")
    with pytest.warns(HbvsWarning) as recorded:
        used = bag_camera(tmp_path / "other.yaml", source)
    assert np.allclose(used.K, other.K)
    caught = hbvs_warnings(recorded)
    assert len(caught) == 1
    assert "differs from camera_info on /cam/camera_info" in str(caught[0].message)
    save_camera(CAMERA, tmp_path / "same.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # agreeing: no warning
        bag_camera(tmp_path / "same.yaml", source)
    source.close()


def test_missing_or_uncalibrated_camera_info_needs_a_file(tmp_path, open_bag):
    source = open_bag(image_bag(tmp_path / "none", frames(2), info=False))
    with pytest.raises(InputError, match=r"no camera_info on /cam/camera_info.*--calibration"):
        bag_camera(None, source)
    save_camera(CAMERA, tmp_path / "c.yaml")
    assert bag_camera(tmp_path / "c.yaml", source).width == 64
    info = info_msg()
    info.k[:] = 0.0
    bag = write_bag(
        tmp_path / "uncal",
        [
            ("/i", msgs.IMAGE, 0, image_msg(frames(1)[0], 0, "mono8")),
            ("/camera_info", msgs.CAMERA_INFO, 0, info),
        ],
    )
    with pytest.raises(InputError, match="not calibrated"):
        bag_camera(None, open_bag(bag))


def test_an_unusable_camera_info_is_reported_and_a_given_file_used(tmp_path, open_bag):
    info = info_msg()
    info.distortion_model = "equidistant"
    info.d = np.zeros(4)
    bag = write_bag(
        tmp_path / "bag",
        [
            ("/cam/image_raw", msgs.IMAGE, 0, image_msg(frames(1)[0], 0, "mono8")),
            ("/cam/camera_info", msgs.CAMERA_INFO, 0, info),
        ],
    )
    save_camera(CAMERA, tmp_path / "c.yaml")
    with pytest.warns(HbvsWarning, match="equidistant") as caught:
        assert bag_camera(tmp_path / "c.yaml", open_bag(bag)).width == 64
    assert len(hbvs_warnings(caught)) == 1
    with pytest.raises(InputError, match="equidistant"):
        bag_camera(None, open_bag(bag))


def _bad_bags(tmp_path):
    good = image_bag(tmp_path / "good", frames(2))
    two = write_bag(
        tmp_path / "two",
        [
            ("/a", msgs.IMAGE, 0, image_msg(frames(1)[0], 0, "mono8")),
            ("/b", msgs.IMAGE, 0, image_msg(frames(1)[0], 0, "mono8")),
        ],
    )
    empty = write_bag(
        tmp_path / "empty",
        [("/cam/camera_info", msgs.CAMERA_INFO, 0, info_msg())],
        empty=(("/cam/image_raw", msgs.IMAGE),),
    )
    mcap = next(good.glob("*.mcap"))
    (tmp_path / "cut.mcap").write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    (tmp_path / "junk.db3").write_bytes(b"not a database" * 100)
    (tmp_path / "nometa").mkdir()
    (tmp_path / "nometa" / "metadata.yaml").write_text("{not: [yaml")
    return {
        "missing topic": (
            good,
            {"image_topic": "/nope"},
            "has no topic /nope; its image topics: /cam/image_raw",
        ),
        "wrong type": (
            good,
            {"image_topic": "/cam/camera_info"},
            "carries sensor_msgs/msg/CameraInfo, not",
        ),
        "info of wrong type": (
            good,
            {"info_topic": "/cam/image_raw"},
            "carries sensor_msgs/msg/Image, not sensor_msgs/CameraInfo",
        ),
        "info missing": (
            good,
            {"info_topic": "/nope"},
            "has no topic /nope; its camera_info topics: /cam/camera_info",
        ),
        "two image topics": (two, {}, "has 2 image topics \\(/a, /b\\): name one"),
        "empty topic": (empty, {}, "/cam/image_raw in .* holds no messages"),
        "cut mcap": (tmp_path / "cut.mcap", {}, "cannot read the ROS 2 bag .*cut.mcap"),
        "junk db3": (tmp_path / "junk.db3", {}, "cannot read the ROS 2 bag .*junk.db3"),
        "bad metadata": (tmp_path / "nometa", {}, "cannot read the ROS 2 bag .*nometa"),
        "no such bag": (tmp_path / "absent.mcap", {}, "ROS 2 bag not found"),
    }


def test_bad_bags_and_topics_are_one_line_each_on_opening(tmp_path, open_bag):
    for name, (path, kwargs, problem) in _bad_bags(tmp_path).items():
        with pytest.raises(InputError, match=problem) as caught:
            open_bag(path, **kwargs)
        assert "\n" not in str(caught.value), name


def test_a_frame_that_does_not_decode_stops_or_is_skipped(tmp_path, open_bag):
    good = frames(3)
    broken = msgs.typestore().types[msgs.COMPRESSED_IMAGE](
        header=msgs.header(1, "cam"),
        format="jpeg",
        data=np.frombuffer(b"\xff\xd8garbage", np.uint8),
    )
    messages = [
        ("/img", msgs.IMAGE, 0, image_msg(good[0], 0, "mono8")),
        ("/img", msgs.IMAGE, 1, b"\x00\x01\x00\x00\x01"),  # not an Image at all
        ("/img", msgs.IMAGE, 2, image_msg(good[2], 2, "mono8")),
    ]
    bag = write_bag(tmp_path / "bag", messages)
    source = open_bag(bag)
    source.read()
    with pytest.raises(BadFrame, match=r"/img#1 does not deserialize.*--skip-bad-frames"):
        source.read()
    assert source.error is not None
    skipping = open_bag(bag, skip_bad=True)
    got = _all(skipping)
    assert len(got) == 2 and np.array_equal(got[1][1], good[2]) and skipping.skipped == ["/img#1"]
    jpeg = write_bag(tmp_path / "jpeg", [("/c/compressed", msgs.COMPRESSED_IMAGE, 0, broken)])
    with pytest.raises(BadFrame, match="/c/compressed#0 does not decode"):
        open_bag(jpeg).read()


def test_a_bag_damaged_mid_way_ends_the_frames_with_one_line(tmp_path, open_bag):
    from hbvs.config import resolve_config
    from hbvs.control.base import Command, Status
    from hbvs.core.measurement import Measurement
    from hbvs.record.bag import BagWriter
    from hbvs.runtime.step import RunInfo, Step

    writer = BagWriter(tmp_path / "bag")  # zstd-compressed chunks of about 1 MB
    writer.start(RunInfo(resolve_config(), CAMERA, None, simulated=True))
    rng = np.random.default_rng(0)
    for k in range(12):
        image = rng.integers(0, 8, (480, 640), dtype=np.uint8)  # compressible
        m = Measurement.invalid(0.1 * k, "test")
        writer.step(Step(k, 0.1 * k, m, Command.stop(Status.HOLD, ""), (0, 0), (0, 0), image, m))
    writer.close()
    mcap = tmp_path / "bag" / "bag.mcap"
    data = bytearray(mcap.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(64)
    mcap.write_bytes(data)
    source = open_bag(tmp_path / "bag")
    read = 0
    with pytest.raises(InputError, match=r"is damaged after \d+ frames") as caught:
        while True:
            source.read()
            read += 1
    assert 0 < read < 12 and source.error == str(caught.value) and "\n" not in source.error


def gappy_bag(path, keep, images=None, camera=CAMERA):
    """Twenty frames of a 10 Hz camera (``images``, default random), only those ``keep(k)``
    recorded (each with its camera_info)."""
    out = []
    for k, img in enumerate(images or frames(20)):
        ns = 5 * 10**9 + k * 10**8
        if keep(k):
            out.append(("/cam/image_raw", msgs.IMAGE, ns, image_msg(img, ns, "mono8")))
            out.append(("/cam/camera_info", msgs.CAMERA_INFO, ns, info_msg(camera, ns)))
    return write_bag(path, out)


def test_the_frames_a_recording_lost_are_counted_by_their_stamps(tmp_path, open_bag):
    source = open_bag(gappy_bag(tmp_path / "bag", lambda k: k % 3 != 1))
    assert len(_all(source)) == 13  # 0, 2, 3, 5, 6, ... 17, 18
    gaps = source.frame_gaps()
    assert gaps.frames == 13 and gaps.expected == 19 and gaps.missing == 6
    assert gaps.longest_gap_s == pytest.approx(0.2)
    whole = open_bag(gappy_bag(tmp_path / "whole", lambda k: True))
    _all(whole)
    assert whole.frame_gaps().missing == 0
