"""A simulated e-puck on a pseudo-terminal: answers as the advanced sercom firmware does.

For tests, for trying ``hbvs drive`` and ``hbvs run`` without a robot, and for hardware-in-the-
loop runs: the wheel speeds it is sent move a simulated pose (exact unicycle over wall-clock
time), which a rendered camera can look from. POSIX only (``pty``).
"""

from __future__ import annotations

import os
import select
import struct
import threading
import time
from collections.abc import Callable

import cv2
import numpy as np

from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle
from hbvs.robot.diffdrive import DiffDrive

WELCOME = (
    b"\x0c\x07WELCOME to the SerCom protocol on e-Puck\r\n"
    b'the EPFL education robot type "H" for help\r\n'
)
_D, _E, _I = ((-ord(c)) & 0xFF for c in "DEI")


def rgb565_bytes(bgr: np.ndarray) -> bytes:
    """An 8-bit BGR image as the e-puck's RGB565 bytes (big-endian per pixel)."""
    b, g, r = (bgr[..., k].astype(np.uint16) for k in range(3))
    px = ((r >> 3) << 11) | ((g >> 2) << 5) | (b >> 3)
    return px.astype(">u2").tobytes()


class SimulatedEpuck:
    """The firmware's behaviour on the master side of a pty; ``port`` is the slave to open.

    Parameters
    ----------
    start : Pose
        Initial pose of the simulated robot.
    robot : DiffDrive
        Geometry that turns wheel speeds into motion.
    camera : callable, optional
        ``camera(pose) -> BGR image`` for the ``-I`` image command (40x40 by default).
    max_steps : int
        The firmware's clamp on wheel speeds (1000 e-puck1, 1100 e-puck2).
    welcome : bool
        Print the start-up banner, as the robot does.
    reply : callable, optional
        ``reply(request, answer) -> bytes``: what is sent back instead of the firmware's
        ``answer`` to a framed ``request`` (``b""`` for requests the firmware does not answer),
        to play a robot, a port or a baud rate that answers garbage.

    Attributes
    ----------
    received : list of bytes
        Every request, as framed (ASCII lines with their CR, binary chains with their 0x00).
    log : list of (float, bytes)
        The same requests with the ``time.monotonic()`` at which each one arrived.
    """

    def __init__(
        self,
        start: Pose | None = None,
        robot: DiffDrive | None = None,
        camera: Callable[[Pose], np.ndarray] | None = None,
        max_steps: int = 1000,
        welcome: bool = True,
        reply: Callable[[bytes, bytes], bytes] | None = None,
    ) -> None:
        import pty
        import tty

        self.robot = robot or DiffDrive()
        self.camera = camera
        self.max_steps = max_steps
        self.master, self._slave = pty.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self.received: list[bytes] = []  # every request, as framed
        self.log: list[tuple[float, bytes]] = []  # and when it arrived (time.monotonic())
        self.reply = reply
        self.window = (1, 40, 40)  # camera mode (1 colour RGB565, 0 grey), width, height
        self.speed = (0, 0)
        self._pose = start if start is not None else Pose(0.0, 0.0, 0.0)
        self._since = time.monotonic()
        self._lock = threading.Lock()
        self._running = True
        if welcome:
            os.write(self.master, WELCOME)
        self._thread = threading.Thread(target=self._serve, name="simulated-epuck", daemon=True)
        self._thread.start()

    # --- state ----------------------------------------------------------------------------

    def _advance(self) -> None:
        now = time.monotonic()
        v, w = self.robot.from_steps(*self.speed)
        self._pose = integrate_unicycle(self._pose, v, w, now - self._since)
        self._since = now

    @property
    def pose(self) -> Pose:
        """The simulated pose now."""
        with self._lock:
            self._advance()
            return self._pose

    def place(self, pose: Pose) -> None:
        """Pick the robot up and put it down at ``pose`` (its wheels keep their speeds)."""
        with self._lock:
            self._advance()
            self._pose = pose

    def _set_speed(self, left: int, right: int) -> None:
        with self._lock:
            self._advance()
            clamp = self.max_steps
            self.speed = (max(-clamp, min(clamp, left)), max(-clamp, min(clamp, right)))

    # --- protocol -------------------------------------------------------------------------

    def _reply_ascii(self, line: bytes) -> bytes:
        text = line.decode("ascii", errors="replace").strip()
        if not text:
            return b""
        letter = text[0] if text[0] in "bg" else text[0].upper()
        args = text.split(",")[1:]
        try:
            if letter == "D":
                self._set_speed(int(args[0]), int(args[1]))
                return b"d\r\n"
            if letter == "E":
                return f"e,{self.speed[0]},{self.speed[1]}\r\n".encode()
            if letter == "S":
                self._set_speed(0, 0)
                return b"s\r\n"
            if letter == "J":
                mode, w, h = int(args[0]), int(args[1]), int(args[2])
                if w * h * (2 if mode == 1 else 1) > 4056:
                    mode, w, h = 1, 40, 40  # the firmware falls back to 40x40 colour
                self.window = (mode, w, h)
                return b"j\r\n"
            if letter == "V":
                return b"v,Version 2.0 (simulated) hbvs\r\nHW version: simulated\r\n"
        except (IndexError, ValueError):
            pass
        return b"z,Command not found\r\n"

    def _reply_binary(self, chain: bytes) -> bytes:
        out = b""
        i = 0
        while i < len(chain):
            c = chain[i]
            if c == _D and len(chain) >= i + 5:
                left, right = struct.unpack("<hh", chain[i + 1 : i + 5])
                self._set_speed(left, right)
                i += 5
                continue
            if c == _E:
                out += struct.pack("<hh", *self.speed)
            elif c == _I:
                mode, w, h = self.window
                img = self.camera(self.pose) if self.camera else np.zeros((h, w, 3), np.uint8)
                img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
                if img.ndim == 2:
                    img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
                if mode == 1:
                    out += bytes([1, w, h]) + rgb565_bytes(img)
                else:
                    out += bytes([0, w, h]) + cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).tobytes()
            i += 1
        return out

    def _serve(self) -> None:
        buf = b""
        while self._running:
            try:
                ready, _, _ = select.select([self.master], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(self.master, 4096)
            except OSError:
                return
            if not data:
                return
            arrived = time.monotonic()
            buf += data
            while buf:
                if buf[0] & 0x80:  # binary chain up to its 0x00 (a -D payload may hold 0x00)
                    end = self._binary_end(buf)
                    if end is None:
                        break
                    chain, buf = buf[:end], buf[end + 1 :]
                    request = chain + b"\x00"
                    reply = self._reply_binary(chain)
                else:
                    buf = buf.lstrip(b"\r\n")
                    cut = min((k for k in (buf.find(b"\r"), buf.find(b"\n")) if k >= 0), default=-1)
                    if cut < 0:
                        break
                    line, buf = buf[:cut], buf[cut + 1 :]
                    request = line + b"\r"
                    reply = self._reply_ascii(line)
                self.log.append((arrived, request))
                self.received.append(request)
                if self.reply is not None:
                    reply = self.reply(request, reply)
                if reply:
                    try:
                        os.write(self.master, reply)
                    except OSError:
                        return

    @staticmethod
    def is_stop(request: bytes) -> bool:
        """Whether a framed request stops the motors (ASCII ``S``, or binary ``-D`` 0, 0)."""
        if request.rstrip(b"\r\n").upper() == b"S":
            return True
        return request[:1] == bytes([_D]) and request[1:5] == b"\0\0\0\0"

    def stop_times(self) -> list[float]:
        """When each stop request arrived (``time.monotonic()``)."""
        return [t for t, request in list(self.log) if self.is_stop(request)]

    @staticmethod
    def _binary_end(buf: bytes) -> int | None:
        """Index of the 0x00 that ends the binary chain at the start of ``buf``, if complete."""
        i = 0
        while i < len(buf):
            c = buf[i]
            if c == 0:
                return i
            if c == _D:
                if len(buf) < i + 5:
                    return None
                i += 5
            else:
                i += 1
        return None

    def vanish(self) -> None:
        """Close the port from the robot's side, as a robot that runs out of battery would."""
        self._running = False
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def close(self) -> None:
        """Stop serving and release the pty."""
        self.vanish()
        self._thread.join(timeout=1.0)

    def __enter__(self) -> SimulatedEpuck:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
