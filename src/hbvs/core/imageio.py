"""Reading images, and checking images handed over in memory, with errors a user can act on.

Images in memory (from a camera, from your own code through the library API) are numpy arrays
``H x W`` (grey), ``H x W x 1``, ``H x W x 3`` (BGR) or ``H x W x 4`` (BGRA), of one of the
dtypes in :data:`IMAGE_DTYPES`. They are brought to 8 bits as follows:

- ``uint8``: as it is;
- ``uint16``: the full 16-bit range onto 0-255 (divided by 257, rounded), so a 16-bit camera's
  dark image keeps its texture instead of saturating;
- ``float32``, ``float64``: values in ``[0, 1]`` (the convention of OpenCV and scikit-image),
  times 255, rounded; values outside are clipped. NaN or infinite pixels are an error.

Any other dtype (signed integers, ``bool``, complex, objects) is an
:class:`~hbvs.core.errors.InputError` that says how to convert it.

Image files are read by OpenCV after their size has been read from the header (Pillow reads
only the header): a file larger than :data:`MAX_IMAGE_FILE_BYTES` or an image of more than
:data:`MAX_IMAGE_PIXELS` pixels is refused before anything is decoded.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.errors import InputError

#: Largest image, in pixels (width x height), hbvs decodes: 50 megapixels (8660 x 5773, or a
#: 50 MP phone photo). A decoded BGR image of this size takes 150 MB.
MAX_IMAGE_PIXELS = 50_000_000
#: Largest image file hbvs reads, bytes (1 GiB).
MAX_IMAGE_FILE_BYTES = 1 << 30
#: The dtypes an image in memory may have (see the module's notes for how each is converted).
IMAGE_DTYPES = ("uint8", "uint16", "float32", "float64")


def image_size(path: Path) -> tuple[int, int]:
    """``(width, height)`` of an image file, read from its header only.

    Raises
    ------
    InputError
        The file is not an image whose header can be read (PNG, JPEG, BMP, TIFF, PGM/PPM,
        WebP and the other formats Pillow identifies), or it claims more pixels than
        :data:`MAX_IMAGE_PIXELS`.
    """
    from PIL import Image

    path = Path(path)
    limit = f"the limit is {MAX_IMAGE_PIXELS:,} pixels"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                width, height = im.size
    except Image.DecompressionBombError:
        raise InputError(f"image too large: {path} ({limit})") from None
    except Exception:
        raise InputError(f"not an image (cannot read its header): {path}") from None
    if width * height > MAX_IMAGE_PIXELS:
        raise InputError(f"image too large: {path} is {width}x{height} ({limit})")
    if width < 1 or height < 1:
        raise InputError(f"not an image (its header says {width}x{height}): {path}")
    return width, height


def _check_png(path: Path) -> None:
    """Refuse a damaged PNG (a chunk's checksum wrong, the file cut short) before OpenCV
    decodes it, which would print libpng's own lines before hbvs's one.
    """
    from PIL import Image

    with open(path, "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n":
            return
    try:
        with Image.open(path) as im:
            im.verify()
    except Exception as exc:
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"not an image (a damaged PNG file: {why}): {path}") from None


def read_image(path: Path, grey: bool = False) -> np.ndarray:
    """Read an image file (8-bit; colour as BGR unless ``grey``).

    The size is checked from the file's header before anything is decoded.

    Raises
    ------
    InputError
        The file is missing, a folder, empty, larger than :data:`MAX_IMAGE_FILE_BYTES`, not an
        image, an image of more than :data:`MAX_IMAGE_PIXELS` pixels, or one OpenCV cannot
        decode.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"image not found: {path}")
    if path.is_dir():
        raise InputError(f"expected an image file, got a folder: {path}")
    if not path.is_file():  # a device, a pipe, a socket: no size to check, maybe no end
        raise InputError(f"expected an image file, got a device or a pipe: {path}")
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read the image {path}: {exc.strerror or exc}") from None
    if size == 0:
        raise InputError(f"image file is empty: {path}")
    if size > MAX_IMAGE_FILE_BYTES:
        raise InputError(
            f"image file too large: {path} has {size:,} bytes (the limit is "
            f"{MAX_IMAGE_FILE_BYTES:,})"
        )
    image_size(path)
    _check_png(path)
    try:
        data = np.fromfile(path, dtype=np.uint8)
    except OSError as exc:
        raise InputError(f"cannot read the image {path}: {exc.strerror or exc}") from None
    image = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"not an image (OpenCV cannot decode it): {path}")
    return image


def check_image(image: object, name: str = "image") -> np.ndarray:
    """An image handed over in memory, checked and brought to 8 bits (channels kept).

    Parameters
    ----------
    image : numpy.ndarray
        ``H x W``, ``H x W x 1``, ``H x W x 3`` (BGR) or ``H x W x 4`` (BGRA), of a dtype in
        :data:`IMAGE_DTYPES` (converted as the module's notes say).
    name : str
        What the image is, for the message (``"image"``, ``"camera frame"``).

    Raises
    ------
    InputError
        ``None``, not a numpy array, an empty array, a shape or dtype other than those above,
        or a float image with NaN or infinite pixels.
    """
    if image is None:
        raise InputError(f"the {name} is None: the camera read failed or nothing was passed")
    if not isinstance(image, np.ndarray):
        raise InputError(f"the {name} must be a numpy array, got {type(image).__name__}")
    ok_shape = image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 3, 4))
    if not ok_shape:
        raise InputError(
            f"the {name} has shape {image.shape}: expected H x W (grey), H x W x 3 (BGR) or "
            "H x W x 4 (BGRA)"
        )
    if image.size == 0:
        raise InputError(f"the {name} is empty (shape {image.shape})")
    return _to_uint8(image, name)


def _to_uint8(image: np.ndarray, name: str) -> np.ndarray:
    kind = image.dtype
    if kind == np.uint8:
        return image
    if kind == np.uint16:
        return cv2.convertScaleAbs(image, alpha=1.0 / 257.0)
    if kind in (np.float32, np.float64):
        if not np.isfinite(image).all():
            raise InputError(f"the {name} has NaN or infinite pixels")
        return cv2.convertScaleAbs(np.clip(image, 0.0, 1.0), alpha=255.0)
    raise InputError(
        f"the {name} has dtype {kind}, which hbvs does not read: use one of "
        f"{', '.join(IMAGE_DTYPES)} (floats in [0, 1]), e.g. image.astype(np.uint8)"
    )


def to_grey(image: np.ndarray) -> np.ndarray:
    """8-bit single-channel version of an image (grey, BGR or BGRA; dtypes as
    :func:`check_image` converts them).

    Raises
    ------
    InputError
        An image :func:`check_image` refuses.
    """
    image = check_image(image)
    if image.ndim == 2:
        return image
    if image.shape[2] == 1:
        return image[:, :, 0]
    code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
    return cv2.cvtColor(image, code)
