"""Image files and images in memory: sizes checked from the header before decoding, dtypes
converted as documented, everything else one InputError."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest

from hbvs.core import imageio
from hbvs.core.errors import InputError
from hbvs.core.imageio import MAX_IMAGE_PIXELS, check_image, image_size, read_image, to_grey


def _png_header_only(path, width: int, height: int) -> None:
    """A PNG that claims ``width x height`` with a tiny (wrong) body: what a bomb looks like."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = zlib.compress(b"\0" * 4096)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat))


@pytest.fixture
def no_decoding(monkeypatch):
    """Fail the test if anything is decoded."""

    def refuse(*args, **kwargs):
        raise AssertionError("the image was decoded")

    monkeypatch.setattr(imageio.cv2, "imdecode", refuse)


@pytest.mark.parametrize(
    ("width", "height"),
    [(20000, 20000), (MAX_IMAGE_PIXELS + 1, 1), (10000, 5001), (65535, 65535)],
)
def test_a_huge_image_is_refused_from_its_header_before_decoding(
    tmp_path, no_decoding, width, height
):
    path = tmp_path / "bomb.png"
    _png_header_only(path, width, height)
    with pytest.raises(InputError, match="image too large") as err:
        read_image(path)
    assert "50,000,000 pixels" in str(err.value) and "\n" not in str(err.value)


def test_an_image_at_the_limit_passes_the_header_check(tmp_path):
    path = tmp_path / "wide.png"
    _png_header_only(path, 10000, 5000)
    assert image_size(path) == (10000, 5000)


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path, monkeypatch, no_decoding):
    path = tmp_path / "big.png"
    cv2.imwrite(str(path), np.zeros((64, 64), np.uint8))
    monkeypatch.setattr(imageio, "MAX_IMAGE_FILE_BYTES", 10)
    with pytest.raises(InputError, match="image file too large"):
        read_image(path)


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"not an image at all", "not an image"),
        (b"\x89PNG\r\n\x1a\n", "not an image"),  # a signature and nothing else
        (b"\xff\xd8\xff", "not an image"),  # a JPEG start and nothing else
    ],
    ids=["text", "bare PNG signature", "bare JPEG start"],
)
def test_what_is_not_an_image_is_one_input_error(tmp_path, data, words):
    path = tmp_path / "x.png"
    path.write_bytes(data)
    with pytest.raises(InputError, match=words):
        read_image(path)


def test_a_device_or_a_pipe_is_not_an_image_file(tmp_path):
    """/dev/zero has no size and no end; a pipe may have no writer: refused, never read."""
    import os

    fifo = tmp_path / "cam.png"
    os.mkfifo(fifo)
    for path in ("/dev/zero", fifo):
        with pytest.raises(InputError, match="expected an image file, got a device or a pipe"):
            read_image(path)


def test_a_truncated_image_is_one_input_error(tmp_path):
    path = tmp_path / "cut.png"
    cv2.imwrite(str(path), np.random.default_rng(0).integers(0, 255, (64, 64), np.uint8))
    path.write_bytes(path.read_bytes()[:120])
    with pytest.raises(InputError, match="not an image"):
        read_image(path)


def test_valid_images_read_as_before(tmp_path):
    img = np.random.default_rng(1).integers(0, 255, (30, 40, 3), np.uint8)
    cv2.imwrite(str(tmp_path / "a.png"), img)
    assert (read_image(tmp_path / "a.png") == img).all()
    assert read_image(tmp_path / "a.png", grey=True).shape == (30, 40)


@pytest.mark.parametrize(
    ("image", "expected"),
    [
        (np.full((2, 2), 65535, np.uint16), 255),
        (np.full((2, 2), 257 * 100, np.uint16), 100),
        (np.full((2, 2), 1.0, np.float32), 255),
        (np.full((2, 2), 0.5, np.float64), 128),
        (np.full((2, 2), 7.0, np.float64), 255),  # clipped
        (np.full((2, 2), -1.0, np.float32), 0),  # clipped
        (np.full((2, 2, 1), 9, np.uint8), 9),
        (np.full((2, 2, 3), 200, np.uint8), 200),
        (np.full((2, 2, 4), 0.2, np.float32), 51),
    ],
    ids=[
        "16-bit white",
        "16-bit grey",
        "float32 white",
        "float64 grey",
        "float over 1",
        "float below 0",
        "H x W x 1",
        "BGR",
        "BGRA float",
    ],
)
def test_to_grey_converts_as_documented(image, expected):
    grey = to_grey(image)
    assert grey.dtype == np.uint8 and grey.shape == (2, 2)
    assert (grey == expected).all()


def test_16_bit_texture_survives_where_it_used_to_saturate():
    rng = np.random.default_rng(2)
    eight = rng.integers(0, 255, (16, 16), np.uint8)
    assert (to_grey(eight.astype(np.uint16) * 257) == eight).all()


@pytest.mark.parametrize(
    ("image", "words"),
    [
        (None, "is None"),
        ([1, 2], "numpy array"),
        (np.zeros(5, np.uint8), "shape"),
        (np.zeros((4, 4, 2), np.uint8), "shape"),
        (np.zeros((0, 4), np.uint8), "empty"),
        (np.zeros((4, 4), np.int32), "dtype int32"),
        (np.zeros((4, 4), bool), "dtype bool"),
        (np.array([[np.nan]]), "NaN"),
    ],
)
def test_check_image_refuses_with_one_line(image, words):
    with pytest.raises(InputError, match=words) as err:
        check_image(image, "camera frame")
    assert "camera frame" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("damage", ["checksum", "cut short"])
def test_a_damaged_png_is_one_line_and_no_libpng_line(tmp_path, damage):
    """libpng prints its own lines when OpenCV decodes a damaged PNG: it is refused first."""
    import subprocess
    import sys

    _, buf = cv2.imencode(".png", np.random.default_rng(0).integers(0, 255, (60, 80), np.uint8))
    data = bytearray(buf.tobytes())
    if damage == "checksum":
        data[60:80] = b"x" * 20
    else:
        data = data[: len(data) // 2]
    bad = tmp_path / "bad.png"
    bad.write_bytes(bytes(data))
    with pytest.raises(InputError, match="a damaged PNG file"):
        read_image(bad)
    res = subprocess.run(
        [sys.executable, "-m", "hbvs", "estimate", str(bad), str(bad)],
        capture_output=True,
        text=True,
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(lines) == 1, lines
    assert "damaged PNG" in lines[0] and "libpng" not in res.stderr
