"""ROS 2 message conversions without ROS: exact pixels per encoding, CompressedImage, camera_info.

The messages are plain namespaces with the fields of ``sensor_msgs`` messages, built by hand
byte by byte, so that the expected pixels do not come from the code under test.
"""

from __future__ import annotations

import array
import struct
import zlib
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.errors import InputError
from hbvs.core.geometry import intrinsic_matrix
from hbvs.robot.ros2_convert import (
    ENCODINGS,
    array_to_image_fields,
    camera_from_info,
    compressed_to_array,
    describe_mismatch,
    image_to_array,
    info_fields,
)


def image_msg(encoding, width, height, step, data, bigendian=0):
    return SimpleNamespace(
        encoding=encoding,
        width=width,
        height=height,
        step=step,
        is_bigendian=bigendian,
        data=bytes(data),
    )


PAD = [99, 99]  # row padding: must never show up in the image


@pytest.mark.parametrize(
    ("encoding", "rows", "expected"),
    [
        (
            "rgb8",
            [[10, 20, 30, 40, 50, 60], [70, 80, 90, 100, 110, 120]],
            [[[30, 20, 10], [60, 50, 40]], [[90, 80, 70], [120, 110, 100]]],
        ),
        (
            "bgr8",
            [[10, 20, 30, 40, 50, 60], [70, 80, 90, 100, 110, 120]],
            [[[10, 20, 30], [40, 50, 60]], [[70, 80, 90], [100, 110, 120]]],
        ),
        (
            "rgba8",
            [[10, 20, 30, 255, 40, 50, 60, 0], [70, 80, 90, 1, 100, 110, 120, 2]],
            [[[30, 20, 10], [60, 50, 40]], [[90, 80, 70], [120, 110, 100]]],
        ),
        (
            "bgra8",
            [[10, 20, 30, 255, 40, 50, 60, 0], [70, 80, 90, 1, 100, 110, 120, 2]],
            [[[10, 20, 30], [40, 50, 60]], [[70, 80, 90], [100, 110, 120]]],
        ),
        ("mono8", [[5, 250], [0, 128]], [[5, 250], [0, 128]]),
        (
            "8UC4",
            [[1, 2, 3, 4, 5, 6, 7, 8], [9, 10, 11, 12, 13, 14, 15, 16]],
            [[[1, 2, 3], [5, 6, 7]], [[9, 10, 11], [13, 14, 15]]],
        ),
    ],
)
def test_8_bit_encodings_give_exact_bgr_or_grey_pixels_and_skip_row_padding(
    encoding, rows, expected
):
    step = len(rows[0]) + len(PAD)
    data = [b for row in rows for b in [*row, *PAD]]
    out = image_to_array(image_msg(encoding, 2, 2, step, data))
    assert out.dtype == np.uint8
    np.testing.assert_array_equal(out, np.array(expected, np.uint8))


@pytest.mark.parametrize("bigendian", [0, 1])
def test_mono16_honours_byte_order_and_scales_to_8_bits(bigendian):
    values = [[0, 128, 129], [257, 32768, 65535]]  # -> 0, 0, 1, 1, 128, 255
    order = ">" if bigendian else "<"
    rows = [np.array(r, dtype=f"{order}u2").tobytes() + bytes(PAD) for r in values]
    msg = image_msg("mono16", 3, 2, 8, b"".join(rows), bigendian)
    np.testing.assert_array_equal(image_to_array(msg), [[0, 0, 1], [1, 128, 255]])


@pytest.mark.parametrize(
    "data", [bytes([1, 2, 3, 4]), array.array("B", [1, 2, 3, 4]), [1, 2, 3, 4]]
)
def test_image_data_may_be_bytes_an_array_or_a_list(data):
    msg = SimpleNamespace(encoding="mono8", width=2, height=2, step=2, is_bigendian=0, data=data)
    np.testing.assert_array_equal(image_to_array(msg), [[1, 2], [3, 4]])


def test_an_unknown_encoding_is_refused_by_name():
    with pytest.raises(InputError, match=r"'yuv422'.*bgra8"):
        image_to_array(image_msg("yuv422", 2, 1, 4, [0] * 4))


@pytest.mark.parametrize(("step", "size"), [(5, 12), (6, 11)])
def test_short_rows_or_short_data_are_refused(step, size):
    with pytest.raises(InputError, match="inconsistent"):
        image_to_array(image_msg("rgb8", 2, 2, step, [0] * size))


def test_the_last_row_needs_no_padding():
    """A publisher may cut the padding of the last row: rows are still read right."""
    data = [1, 2, 9, 3, 4]  # step 3, two pixels per row, last row unpadded
    np.testing.assert_array_equal(
        image_to_array(image_msg("mono8", 2, 2, 3, data)), [[1, 2], [3, 4]]
    )


def compressed(data, fmt):
    return SimpleNamespace(format=fmt, data=bytes(data))


@pytest.fixture
def colour() -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.integers(0, 256, (6, 5, 3), dtype=np.uint8)


@pytest.mark.parametrize("fmt", ["png", "rgb8; png compressed bgr8", "PNG", ""])
def test_png_decodes_to_the_exact_bgr_pixels(colour, fmt):
    ok, data = cv2.imencode(".png", colour)
    assert ok
    np.testing.assert_array_equal(compressed_to_array(compressed(data, fmt)), colour)


def test_png_with_alpha_and_16_bit_grey(colour):
    bgra = np.dstack([colour, np.full(colour.shape[:2], 7, np.uint8)])
    _, data = cv2.imencode(".png", bgra)
    np.testing.assert_array_equal(compressed_to_array(compressed(data, "png")), colour)
    grey16 = np.array([[0, 257, 65535]], np.uint16)
    _, data = cv2.imencode(".png", grey16)
    np.testing.assert_array_equal(compressed_to_array(compressed(data, "png")), [[0, 1, 255]])


@pytest.mark.parametrize("fmt", ["jpeg", "bgr8; jpeg compressed bgr8", "jpg"])
def test_jpeg_keeps_the_colours_in_bgr_order(fmt):
    """Pure red, green and blue blocks (JPEG is lossy: within a few grey levels)."""
    image = np.zeros((16, 48, 3), np.uint8)
    image[:, :16] = (0, 0, 255)  # red
    image[:, 16:32] = (0, 255, 0)  # green
    image[:, 32:] = (255, 0, 0)  # blue
    _, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 95])
    out = compressed_to_array(compressed(data, fmt))
    assert out.shape == image.shape
    centres = out[8, [4, 20, 44]].astype(int)
    np.testing.assert_allclose(centres, [[0, 0, 255], [0, 255, 0], [255, 0, 0]], atol=12)


def test_grey_jpeg_stays_grey():
    grey = np.tile(np.arange(0, 256, 16, dtype=np.uint8), (8, 1))
    _, data = cv2.imencode(".jpg", grey, [cv2.IMWRITE_JPEG_QUALITY, 100])
    out = compressed_to_array(compressed(data, "mono8; jpeg compressed mono8"))
    assert out.shape == grey.shape
    np.testing.assert_allclose(out.astype(int), grey.astype(int), atol=3)


def test_compressed_depth_other_codecs_and_garbage_are_refused(colour):
    _, png = cv2.imencode(".png", colour)
    with pytest.raises(InputError, match="compressedDepth"):
        compressed_to_array(compressed(png, "16UC1; compressedDepth png"))
    with pytest.raises(InputError, match="JPEG and PNG only"):
        compressed_to_array(compressed(png, "theora"))
    with pytest.raises(InputError, match="not a JPEG or PNG"):
        compressed_to_array(compressed(png, "jpeg"))  # says JPEG, holds PNG
    with pytest.raises(InputError, match="not a JPEG or PNG"):
        compressed_to_array(compressed(b"hello", ""))
    with pytest.raises(InputError, match="does not decode"):
        compressed_to_array(compressed(b"\xff\xd8" + bytes(20), "jpeg"))


def info_msg(**over):
    fields = {
        "width": 640,
        "height": 480,
        "distortion_model": "plumb_bob",
        "d": [-0.1, 0.02, 0.001, -0.002, 0.0],
        "k": [940.8, 0.0, 320.1, 0.0, 942.7, 223.6, 0.0, 0.0, 1.0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": SimpleNamespace(x_offset=0, y_offset=0, width=0, height=0),
    }
    fields.update(over)
    return SimpleNamespace(**fields)


def test_camera_info_gives_the_calibration():
    cam = camera_from_info(info_msg())
    assert (cam.width, cam.height) == (640, 480)
    np.testing.assert_array_equal(cam.K, [[940.8, 0, 320.1], [0, 942.7, 223.6], [0, 0, 1]])
    np.testing.assert_array_equal(cam.dist, [-0.1, 0.02, 0.001, -0.002, 0.0])


def test_camera_info_special_cases():
    assert camera_from_info(info_msg(k=[0.0] * 9)) is None  # uncalibrated
    assert not camera_from_info(info_msg(d=[], distortion_model="")).has_distortion
    full = SimpleNamespace(x_offset=0, y_offset=0, width=640, height=480)
    assert camera_from_info(info_msg(roi=full, binning_x=1)) is not None
    eight = camera_from_info(info_msg(distortion_model="rational_polynomial", d=[0.01] * 8))
    assert eight.dist.size == 8


@pytest.mark.parametrize(
    ("over", "match"),
    [
        ({"distortion_model": "equidistant", "d": [0.1, 0, 0, 0]}, "equidistant"),
        ({"d": [0.1, 0.0, 0.0, 0.0]}, "4 plumb_bob coefficients"),
        ({"binning_x": 2}, "binned or cropped"),
        ({"roi": SimpleNamespace(x_offset=10, y_offset=0, width=320, height=240)}, "cropped"),
        ({"width": 0}, "not a usable calibration"),
        ({"k": [1.0, 2.0]}, "2 numbers in k"),
    ],
)
def test_camera_info_that_hbvs_cannot_use_is_refused(over, match):
    with pytest.raises(InputError, match=match):
        camera_from_info(info_msg(**over))


def test_info_fields_round_trip_through_camera_from_info():
    cam = Camera(
        320, 240, intrinsic_matrix(300.0, 301.0, 159.5, 119.5), np.array([0.1, -0.2, 0, 0, 0.3])
    )
    back = camera_from_info(SimpleNamespace(**info_fields(cam)))
    np.testing.assert_array_equal(back.K, cam.K)
    np.testing.assert_array_equal(back.dist, cam.dist)
    assert (back.width, back.height) == (320, 240)


def test_mismatch_is_described_beyond_the_tolerance_only():
    base = Camera(640, 480, intrinsic_matrix(500.0, 500.0, 320.0, 240.0))
    assert describe_mismatch(base, base) is None
    near = Camera(640, 480, intrinsic_matrix(503.0, 500.0, 322.0, 240.0))  # within 1 % of fx
    assert describe_mismatch(base, near) is None
    far = Camera(640, 480, intrinsic_matrix(530.0, 500.0, 320.0, 240.0))
    assert "fx 500.0 in the calibration, 530.0 in camera_info" in describe_mismatch(base, far)
    assert "size 640x480" in describe_mismatch(base, base.with_size(320, 240))
    bent = Camera(640, 480, base.K, np.array([0.2, 0, 0, 0, 0]))
    assert "distortion" in describe_mismatch(base, bent)


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
def test_array_to_image_fields_round_trips_every_encoding(encoding):
    rng = np.random.default_rng(5)
    channels = ENCODINGS[encoding][0]
    image = rng.integers(0, 256, (4, 3) if channels == 1 else (4, 3, 3), dtype=np.uint8)
    fields = array_to_image_fields(image, encoding)
    assert fields["step"] == 3 * channels * ENCODINGS[encoding][1]
    np.testing.assert_array_equal(image_to_array(SimpleNamespace(**fields)), image)


def test_images_beyond_the_pixel_limit_are_refused_before_decoding():
    """A PNG bomb (a few kB that decode to 2.5 GB) and a raw Image claiming 64 MP."""
    from hbvs.core.imageio import MAX_IMAGE_PIXELS

    side = 50_000
    assert side * side > MAX_IMAGE_PIXELS

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
        return struct.pack(">I", len(body)) + kind + body + crc

    ihdr = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    idat = zlib.compress(bytes(side + 1) * 4)  # the first rows of zeros; the rest would follow
    bomb = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat)
    bomb += chunk(b"IEND", b"")
    msg = SimpleNamespace(format="png", data=np.frombuffer(bomb, np.uint8))
    with pytest.raises(InputError, match="more than 50,000,000 pixels"):
        compressed_to_array(msg)
    raw = SimpleNamespace(
        height=8000, width=8000, step=8000, encoding="mono8", is_bigendian=0, data=bytes(16)
    )
    with pytest.raises(InputError, match="8000x8000: more than"):
        image_to_array(raw)
