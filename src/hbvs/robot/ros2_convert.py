"""ROS 2 messages to hbvs values and back, without ``rclpy``.

The functions take any object with the message's fields (duck typing): the real
``sensor_msgs`` classes, or plain namespaces in tests. Images come out as the front end takes
them: 8-bit BGR (``H x W x 3``) for colour, 8-bit grey (``H x W``) for mono.

- ``sensor_msgs/Image`` in ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``, ``mono8``, ``mono16``
  (and OpenCV's ``8UC1``, ``8UC3``, ``8UC4``), honouring ``step`` (row padding) and
  ``is_bigendian``; 16-bit grey is scaled to 8 bits (``round(v / 257)``), alpha is dropped.
- ``sensor_msgs/CompressedImage`` in JPEG or PNG (the ``format`` field, e.g. ``jpeg`` or
  ``rgb8; jpeg compressed bgr8``); ``compressedDepth`` and other codecs are refused.
- ``sensor_msgs/CameraInfo`` -> :class:`~hbvs.core.camera.Camera` (``k``, ``d`` in
  ``plumb_bob`` or ``rational_polynomial``, ``width``, ``height``); ``k[0] == 0`` means the
  camera is not calibrated.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import GeometryError, InputError
from hbvs.core.imageio import MAX_IMAGE_PIXELS

#: encoding -> (channels, bytes per channel, channel order of the colour planes)
ENCODINGS: dict[str, tuple[int, int, str]] = {
    "rgb8": (3, 1, "rgb"),
    "bgr8": (3, 1, "bgr"),
    "rgba8": (4, 1, "rgb"),
    "bgra8": (4, 1, "bgr"),
    "mono8": (1, 1, "mono"),
    "mono16": (1, 2, "mono"),
    "8UC1": (1, 1, "mono"),
    "8UC3": (3, 1, "bgr"),
    "8UC4": (4, 1, "bgr"),
}

#: Distortion models a :class:`Camera` holds, with their coefficient counts.
DISTORTION_MODELS = {"plumb_bob": 5, "rational_polynomial": 8}


def _bytes(data: Any) -> np.ndarray:
    """A message's ``data`` (bytes, ``array.array``, a list of ints, numpy) as uint8."""
    try:
        return np.frombuffer(data, np.uint8)
    except TypeError:
        return np.asarray(data, dtype=np.uint8).ravel()


def sixteen_to_eight(values: np.ndarray) -> np.ndarray:
    """16-bit intensities to 8 bits, ``round(v / 257)`` (65535 -> 255, 257 -> 1)."""
    return ((values.astype(np.uint32) + 128) // 257).astype(np.uint8)


def image_to_array(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/Image`` as an 8-bit BGR or grey array.

    Raises
    ------
    InputError
        The encoding is not one hbvs reads, or the data is shorter than ``step * height``.
    """
    encoding = str(msg.encoding)
    if encoding not in ENCODINGS:
        raise InputError(
            f"the ROS 2 image has encoding {encoding!r}, which hbvs does not read: publish one "
            f"of {', '.join(ENCODINGS)}, or a CompressedImage (JPEG, PNG)"
        )
    channels, depth, order = ENCODINGS[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    _check_pixels(width, height, "Image")
    row = width * channels * depth
    data = _bytes(msg.data)
    if width <= 0 or height <= 0 or step < row or data.size < step * (height - 1) + row:
        raise InputError(
            f"the ROS 2 image is inconsistent: {width}x{height} {encoding} needs step >= {row} "
            f"and {row} bytes in each of {height} rows, got step {step} and {data.size} bytes"
        )
    padded = np.zeros(step * height, np.uint8)
    padded[: min(data.size, padded.size)] = data[: padded.size]
    rows = padded.reshape(height, step)[:, :row]
    if depth == 2:
        dtype = np.dtype(">u2" if msg.is_bigendian else "<u2")
        pixels = sixteen_to_eight(rows.copy().view(dtype).reshape(height, width))
        return np.ascontiguousarray(pixels)
    pixels = rows.reshape(height, width, channels)
    if order == "mono":
        return np.ascontiguousarray(pixels[:, :, 0])
    colour = pixels[:, :, :3]
    if order == "rgb":
        colour = colour[:, :, ::-1]
    return np.ascontiguousarray(colour)


def _codec(fmt: str) -> str | None:
    """``jpeg``, ``png`` or ``None`` (not said) from a CompressedImage ``format`` field."""
    text = fmt.lower()
    if "compresseddepth" in text:
        raise InputError(
            "the ROS 2 topic carries compressedDepth (depth images), not camera images: "
            "use the camera's colour or grey image topic"
        )
    if "jpeg" in text or "jpg" in text:
        return "jpeg"
    if "png" in text:
        return "png"
    if text.strip():
        raise InputError(
            f"the ROS 2 CompressedImage has format {fmt!r}: hbvs reads JPEG and PNG only"
        )
    return None


def _check_pixels(width: int, height: int, what: str) -> None:
    """Refuse an image of more than :data:`~hbvs.core.imageio.MAX_IMAGE_PIXELS` before it is
    decoded (a PNG bomb: a few kilobytes that decode to gigabytes).
    """
    if width * height > MAX_IMAGE_PIXELS:
        raise InputError(
            f"the ROS 2 {what} is {width}x{height}: more than {MAX_IMAGE_PIXELS:,} pixels, "
            "which hbvs does not decode"
        )


def _compressed_size(data: np.ndarray, codec: str) -> tuple[int, int]:
    """Width and height from a JPEG's or PNG's header, nothing decoded."""
    import io
    import warnings

    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data.tobytes())) as im:
                return im.size
    except Image.DecompressionBombError:  # beyond Pillow's own limit, far beyond hbvs's
        return MAX_IMAGE_PIXELS + 1, 1
    except Exception:  # no header Pillow reads
        raise InputError(
            f"the ROS 2 CompressedImage ({codec}, {data.size} bytes) does not decode (no "
            "readable header)"
        ) from None


def compressed_to_array(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG or PNG) as an 8-bit BGR or grey array.

    Decoded images are BGR whatever the ``format`` says of the raw image's encoding
    (``image_transport`` compresses colour as BGR and decoding gives BGR back); alpha is
    dropped and 16-bit PNG scaled to 8 bits.

    Raises
    ------
    InputError
        Another codec, or data that does not decode.
    """
    codec = _codec(str(msg.format))
    data = _bytes(msg.data)
    magic = "jpeg" if data[:2].tobytes() == b"\xff\xd8" else None
    magic = "png" if data[:8].tobytes() == b"\x89PNG\r\n\x1a\n" else magic
    if magic is None or (codec is not None and codec != magic):
        said = f"format {str(msg.format)!r}" if codec else "no format"
        raise InputError(
            f"the ROS 2 CompressedImage ({said}, {data.size} bytes) is not a JPEG or PNG image"
        )
    _check_pixels(*_compressed_size(data, magic), "CompressedImage")
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(f"the ROS 2 CompressedImage ({magic}, {data.size} bytes) does not decode")
    if image.dtype == np.uint16:
        image = sixteen_to_eight(image)
    if image.ndim == 3 and image.shape[2] == 4:
        image = image[:, :, :3]
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    return np.ascontiguousarray(image)


def camera_from_info(msg: Any) -> Camera | None:
    """The calibration a ``sensor_msgs/CameraInfo`` holds; ``None`` when ``k[0] == 0``.

    Raises
    ------
    InputError
        A distortion model other than ``plumb_bob`` or ``rational_polynomial``, a binned or
        cropped (ROI) camera_info, a size of zero, or a matrix that is not a camera matrix.
    """
    k = np.asarray(list(msg.k), dtype=float)
    if k.size != 9:
        raise InputError(f"the ROS 2 camera_info has {k.size} numbers in k, not 9")
    if k[0] == 0.0:
        return None
    model = str(msg.distortion_model)
    d = np.asarray(list(msg.d), dtype=float)
    if d.size == 0:
        d = np.zeros(5)
    elif model not in DISTORTION_MODELS:
        raise InputError(
            f"the ROS 2 camera_info uses the distortion model {model!r}: hbvs reads plumb_bob "
            "and rational_polynomial; pass --calibration instead"
        )
    elif d.size != DISTORTION_MODELS[model]:
        raise InputError(
            f"the ROS 2 camera_info has {d.size} {model} coefficients, "
            f"expected {DISTORTION_MODELS[model]}"
        )
    _check_full_frame(msg)
    try:
        return Camera(int(msg.width), int(msg.height), k.reshape(3, 3), d)
    except GeometryError as exc:
        raise InputError(f"the ROS 2 camera_info is not a usable calibration: {exc}") from None


def _check_full_frame(msg: Any) -> None:
    """Refuse binned or cropped camera_info (an ROI of zeros, or the whole image, is full)."""
    bx, by = int(getattr(msg, "binning_x", 0)), int(getattr(msg, "binning_y", 0))
    roi = getattr(msg, "roi", None)
    box = (0, 0, 0, 0)
    if roi is not None:
        box = (int(roi.x_offset), int(roi.y_offset), int(roi.width), int(roi.height))
    full = box in ((0, 0, 0, 0), (0, 0, int(msg.width), int(msg.height)))
    if bx > 1 or by > 1 or not full:
        raise InputError(
            "the ROS 2 camera_info describes a binned or cropped image (binning or roi): hbvs "
            "reads full-frame camera_info only; pass --calibration for the image you publish"
        )


def describe_mismatch(given: Camera, info: Camera, rel_tol: float = 0.01) -> str | None:
    """How a calibration differs from a camera_info, or ``None`` when they agree.

    Sizes must be equal; ``fx, fy, cx, cy`` agree within ``rel_tol`` of ``fx``; distortion
    coefficients within ``rel_tol`` (absolute).
    """
    if (given.width, given.height) != (info.width, info.height):
        return (
            f"size {given.width}x{given.height} in the calibration, "
            f"{info.width}x{info.height} in camera_info"
        )
    tol = rel_tol * given.K[0, 0]
    names = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}
    for name, ij in names.items():
        if abs(given.K[ij] - info.K[ij]) > tol:
            return f"{name} {given.K[ij]:.1f} in the calibration, {info.K[ij]:.1f} in camera_info"
    a, b = np.zeros(8), np.zeros(8)
    a[: min(8, given.dist.size)] = given.dist[:8]
    b[: min(8, info.dist.size)] = info.dist[:8]
    if np.max(np.abs(a - b)) > rel_tol:
        return (
            f"distortion {np.round(a[:5], 3).tolist()} in the calibration, "
            f"{np.round(b[:5], 3).tolist()} in camera_info"
        )
    return None


def info_fields(camera: Camera) -> dict[str, Any]:
    """The ``CameraInfo`` fields of a calibration (``width``, ``height``, ``k``, ``d``, ``r``,
    ``p``, ``distortion_model``): what a publisher or a bag writer sets.
    """
    model = "plumb_bob" if camera.dist.size <= 5 else "rational_polynomial"
    d = np.zeros(DISTORTION_MODELS[model])
    d[: min(d.size, camera.dist.size)] = camera.dist[: d.size]
    return {
        "width": camera.width,
        "height": camera.height,
        "distortion_model": model,
        "d": d.tolist(),
        "k": camera.K.ravel().tolist(),
        "r": np.eye(3).ravel().tolist(),
        "p": np.hstack([camera.K, np.zeros((3, 1))]).ravel().tolist(),
    }


def array_to_image_fields(image: np.ndarray, encoding: str) -> dict[str, Any]:
    """The ``Image`` fields (``height``, ``width``, ``encoding``, ``is_bigendian``, ``step``,
    ``data``) of an 8-bit BGR or grey array in one of the :data:`ENCODINGS` (no padding;
    ``mono16`` little-endian, ``v * 257``).
    """
    if encoding not in ENCODINGS:
        raise InputError(f"unknown image encoding {encoding!r}: use one of {', '.join(ENCODINGS)}")
    channels, depth, order = ENCODINGS[encoding]
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    bgr = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if order == "mono":
        pixels = grey.astype("<u2") * 257 if depth == 2 else grey
    else:
        colour = bgr if order == "bgr" else bgr[:, :, ::-1]
        if channels == 4:
            alpha = np.full((*colour.shape[:2], 1), 255, np.uint8)
            colour = np.concatenate([colour, alpha], axis=2)
        pixels = colour
    h, w = image.shape[:2]
    return {
        "height": h,
        "width": w,
        "encoding": encoding,
        "is_bigendian": 0,
        "step": w * channels * depth,
        "data": np.ascontiguousarray(pixels).tobytes(),
    }
