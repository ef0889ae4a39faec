"""The e-puck over a serial link (pyserial): the "advanced sercom" protocol, ASCII or binary.

ASCII: one request per line, ``D,l,r`` sets the wheel speeds (steps/s) and is answered ``d``,
``E`` is answered ``e,l,r``, ``S`` stops the motors (``s``); an unknown command is answered
``z,Command not found``; every reply ends in CR LF. Binary: each command byte is the negated
letter (``-ord('D')`` = 0xBC), values are little-endian int16, a 0x00 byte ends a chain, and the
robot answers only after it.

Bluetooth (e-puck1, e-puck2 with selector 3) appears as ``/dev/rfcommN`` once bound with
``rfcomm bind``; the e-puck2's USB port (selector 8) as ``/dev/ttyACMN``.

Every reply is checked (its length, its letter, its numbers and their range): one that is not
what the firmware sends is a :class:`~hbvs.core.errors.RobotError` naming the port. A stop is
confirmed where the protocol answers (ASCII ``S`` is answered ``s``; in binary mode the wheel
speeds are read back with ``-E``) and retried for at most ``stop_timeout`` seconds.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from typing import Literal

import numpy as np

from hbvs.core.errors import RobotError
from hbvs.core.geometry import Pose
from hbvs.core.lifetime import Stopping
from hbvs.robot.diffdrive import DiffDrive

Protocol = Literal["ascii", "binary"]

#: Longest ASCII reply line read, bytes (the firmware's longest, the version, is under 100).
MAX_REPLY_BYTES = 256
#: The firmware's camera buffer, bytes: an image header asking for more is malformed.
MAX_IMAGE_BYTES = 4056


def binary_command(letter: str) -> int:
    """The binary-mode command byte of a letter: its ASCII code negated, as an unsigned byte."""
    return (-ord(letter)) & 0xFF


def encode_speed_ascii(left: int, right: int) -> bytes:
    """``D,l,r`` with CR (steps/s)."""
    return f"D,{left},{right}\r".encode("ascii")


def encode_speed_binary(left: int, right: int) -> bytes:
    """``-D``, little-endian int16 left and right, then the 0x00 that ends the chain."""
    return bytes([binary_command("D")]) + struct.pack("<hh", left, right) + b"\x00"


def decode_rgb565(data: bytes, width: int, height: int) -> np.ndarray:
    """The e-puck's RGB565 frame (big-endian per pixel) as an 8-bit BGR image."""
    px = np.frombuffer(data, dtype=">u2", count=width * height).reshape(height, width)
    r = ((px >> 11) & 0x1F).astype(np.uint16) * 255 // 31
    g = ((px >> 5) & 0x3F).astype(np.uint16) * 255 // 63
    b = (px & 0x1F).astype(np.uint16) * 255 // 31
    return np.dstack([b, g, r]).astype(np.uint8)


class EpuckLink:
    """A serial connection to an e-puck.

    Parameters
    ----------
    port : str
        Serial device, e.g. ``/dev/rfcomm0`` or ``/dev/ttyACM0``.
    protocol : {"ascii", "binary"}
        Advanced sercom mode.
    baud : int
        Baud rate (115200 for the e-puck's Bluetooth UART).
    timeout : float
        Seconds to wait for a reply.
    max_steps : int
        Wheel speeds are clamped to ``[-max_steps, max_steps]`` before they are sent; a robot
        that reports speeds outside this range is answering garbage.
    stop_timeout : float
        Seconds a stop is retried for until the robot confirms it.

    Raises
    ------
    RobotError
        pyserial is missing, or the port cannot be opened.
    """

    def __init__(
        self,
        port: str,
        protocol: Protocol = "ascii",
        baud: int = 115200,
        timeout: float = 0.5,
        max_steps: int = 1000,
        stop_timeout: float = 1.0,
    ) -> None:
        try:
            import serial
        except ImportError:
            raise RobotError("the e-puck link needs pyserial: pip install 'hbvs[robot]'") from None
        self._serial_mod = serial
        self._errors: tuple[type[BaseException], ...] = (serial.SerialException, OSError)
        try:
            import termios

            self._errors += (termios.error,)  # pyserial's tcflush on a vanished tty
        except ImportError:
            pass
        self.port = port
        self.where = port  # how messages name the robot (the e-puck2's link: HOST:PORT)
        self.protocol = protocol
        self.max_steps = max_steps
        self.stop_timeout = stop_timeout
        self._lock = threading.RLock()  # the capture thread and the loop share the link
        try:
            self.serial = serial.Serial(port, baud, timeout=timeout, write_timeout=timeout)
        except (serial.SerialException, OSError) as exc:
            raise RobotError(
                f"cannot open the e-puck's serial port {port}: {exc}. Is the robot on and paired "
                "(rfcomm bind), or plugged in, and do you have access to the port?"
            ) from None
        self.closed = False

    # --- transport ------------------------------------------------------------------------

    def _io(self, payload: bytes, reply: int | bytes | None) -> bytes:
        """Send ``payload``; read ``reply`` bytes (an int) or up to a terminator (bytes)."""
        if self.closed:
            raise RobotError(f"the serial link {self.port} is closed")
        try:
            with self._lock:
                self.serial.reset_input_buffer()
                self.serial.write(payload)
                self.serial.flush()
                if reply is None:
                    return b""
                data = (
                    self.serial.read(reply)
                    if isinstance(reply, int)
                    else self.serial.read_until(reply, MAX_REPLY_BYTES)
                )
        except self._errors as exc:
            self.closed = True
            raise RobotError(
                f"the serial link to the e-puck on {self.port} was lost: {exc}"
            ) from None
        if not data:
            raise RobotError(f"the e-puck on {self.port} did not answer in time")
        if isinstance(reply, int) and len(data) != reply:
            raise RobotError(
                f"short answer from the e-puck on {self.port}: {len(data)} of {reply} bytes "
                f"({data!r})"
            )
        if isinstance(reply, bytes) and not data.endswith(reply):
            raise RobotError(
                f"malformed answer from the e-puck on {self.port}: {data[:40]!r} does not end "
                "in CR LF (wrong baud rate or protocol, or not an e-puck?)"
            )
        return data

    def _ascii(self, line: str, letter: str) -> list[str]:
        """Send one ASCII request; the reply's fields after its letter."""
        data = self._io(f"{line}\r".encode("ascii"), b"\r\n")
        text = data.decode("ascii", errors="replace").strip()
        if text.startswith("z"):
            raise RobotError(f"the e-puck on {self.port} did not know the command {line!r}: {text}")
        if text != letter and not text.startswith(letter + ","):
            raise RobotError(
                f"unexpected answer to {line!r} from the e-puck on {self.port}: {text[:40]!r}"
            )
        return text.split(",")[1:]

    def _speeds(self, values: tuple[object, ...], raw: object) -> tuple[int, int]:
        """Two reported wheel speeds, checked: integers within ``[-max_steps, max_steps]``."""
        try:
            left, right = (int(v) for v in values)  # type: ignore[call-overload]
        except (TypeError, ValueError):
            left = right = None
        if left is None or right is None or max(abs(left), abs(right)) > self.max_steps:
            raise RobotError(
                f"malformed wheel speeds from the e-puck on {self.port}: {raw!r} (expected two "
                f"integers within +-{self.max_steps} steps/s; wrong protocol, or not an e-puck?)"
            )
        return left, right

    # --- commands -------------------------------------------------------------------------

    def clamp(self, steps: float) -> int:
        """Round and clamp a wheel speed to the firmware's limit, steps/s (:func:`clamp_steps`)."""
        return clamp_steps(steps, self.max_steps, f"the e-puck on {self.port}")

    def set_speed(self, left: float, right: float) -> tuple[int, int]:
        """Set the wheel speeds (steps/s, clamped); returns what was sent."""
        lt, rt = self.clamp(left), self.clamp(right)
        if self.protocol == "ascii":
            self._ascii(f"D,{lt},{rt}", "d")
        else:
            self._io(encode_speed_binary(lt, rt), None)
        return lt, rt

    def get_speed(self) -> tuple[int, int]:
        """The last commanded wheel speeds (steps/s), as the robot reports them.

        Raises
        ------
        RobotError
            No answer, or not two integers within ``[-max_steps, max_steps]``.
        """
        if self.protocol == "ascii":
            vals = self._ascii("E", "e")
            if len(vals) != 2:
                raise RobotError(
                    f"malformed wheel speeds from the e-puck on {self.port}: {','.join(vals)!r}"
                )
            return self._speeds(tuple(vals), ",".join(vals))
        data = self._io(bytes([binary_command("E"), 0]), 4)
        return self._speeds(struct.unpack("<hh", data), data)

    def stop(self) -> bool:
        """Stop the motors and confirm it; never raises (it is called on every way out).

        The stop is sent again until the robot confirms it (ASCII: the ``s`` answer; binary:
        wheel speeds read back as ``(0, 0)``), for at most ``stop_timeout`` seconds.

        Returns
        -------
        bool
            Whether the robot confirmed the stop (``False``: no confirmation in time, or the
            link is closed or lost).
        """
        deadline = time.monotonic() + self.stop_timeout
        while not self.closed:
            try:
                if self.protocol == "ascii":
                    self._ascii("S", "s")
                    return True
                self._io(encode_speed_binary(0, 0), None)
                if self.get_speed() == (0, 0):
                    return True
            except RobotError:
                pass
            if time.monotonic() >= deadline:
                return False
        return False

    def set_camera(self, mode: int = 1, width: int = 40, height: int = 40, zoom: int = 8) -> None:
        """Set the camera window (ASCII ``J,mode,w,h,zoom``; mode 0 grey, 1 RGB565).

        The firmware's buffer holds at most 4056 bytes: ``width * height * (2 if colour)``.
        """
        size = width * height * (2 if mode == 1 else 1)
        if size > 4056:
            raise RobotError(
                f"the e-puck camera window {width}x{height} needs {size} bytes; at most 4056"
            )
        self._ascii(f"J,{mode},{width},{height},{zoom}", "j")

    def get_image(self) -> np.ndarray:
        """One camera frame (binary ``-I``): 3 header bytes (mode, width, height), then pixels."""
        with self._lock:  # header and pixels in one go: no command may come in between
            header = self._io(bytes([binary_command("I"), 0]), 3)
            mode, w, h = header
            size = w * h * (2 if mode == 1 else 1)
            if mode not in (0, 1) or not 0 < size <= MAX_IMAGE_BYTES:
                raise RobotError(
                    f"malformed image header from the e-puck on {self.port}: mode {mode}, "
                    f"{w}x{h} (expected mode 0 or 1 and at most {MAX_IMAGE_BYTES} bytes)"
                )
            try:
                body = self.serial.read(size)
            except self._errors as exc:
                self.closed = True
                raise RobotError(
                    f"the serial link to the e-puck on {self.port} was lost: {exc}"
                ) from None
        if len(body) != size:
            raise RobotError(
                f"short image from the e-puck on {self.port}: {len(body)} of {size} bytes"
            )
        if mode == 1:
            return decode_rgb565(body, w, h)
        return np.frombuffer(body, np.uint8).reshape(h, w)

    def close(self) -> None:
        """Stop the robot and close the port."""
        self.stop()
        self.closed = True
        try:
            self.serial.close()
        except self._errors:
            pass


def clamp_steps(steps: float, max_steps: int, where: str) -> int:
    """Round and clamp a wheel speed to ``+-max_steps`` steps/s.

    Parameters
    ----------
    steps : float
        The wheel speed, steps/s.
    max_steps : int
        The firmware's limit, steps/s.
    where : str
        The robot, for the message (``"the e-puck on /dev/rfcomm0"``).

    Raises
    ------
    RobotError
        The speed is not a finite number (nothing is sent).
    """
    try:
        finite = math.isfinite(steps)
    except TypeError:
        finite = False
    if not finite:
        raise RobotError(
            f"refusing to send the wheel speed {steps!r} to {where}: not a finite number"
        )
    return int(max(-max_steps, min(max_steps, round(steps))))


class EpuckDrive(Stopping):
    """The loop's drive for an e-puck: ``(v, w)`` to wheel steps/s through its geometry.

    Parameters
    ----------
    link : EpuckLink
        The serial link.
    robot : DiffDrive
        Wheel geometry and limit (``DiffDrive.epuck1()`` or ``epuck2()``).
    """

    def __init__(self, link: EpuckLink, robot: DiffDrive) -> None:
        self.link = link
        self.robot = robot
        self.sent: tuple[int, int] = (0, 0)

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The command the wheels can carry out (curvature kept)."""
        return self.robot.limit(v, w)

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Send the wheel speeds for ``(v, w)``; the robot keeps them until the next command.
        Returns the body velocity of the whole steps per second sent, m/s and rad/s.
        """
        self.sent = self.link.set_speed(*self.robot.to_steps(v, w))
        return self.robot.from_steps(*self.sent)

    def stop(self) -> bool:
        """Stop the motors; whether the robot confirmed it (see :meth:`EpuckLink.stop`)."""
        confirmed = self.link.stop()
        self.sent = (0, 0)
        return confirmed

    def truth(self) -> Pose | None:
        """A real robot has no ground truth."""
        return None
