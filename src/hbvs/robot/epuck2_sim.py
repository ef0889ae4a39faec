"""A simulated e-puck2 in WiFi mode: a TCP server on 127.0.0.1 that streams as the firmware does.

For tests and for trying ``hbvs drive`` and ``hbvs run`` without a robot. Like the real robot
(see :mod:`hbvs.robot.epuck2`) it sends nothing until a first command, then streams every
cycle, with the newest command received (older queued ones are only recorded): the image
packet then the sensor packet as requested, or the empty packet. Its wheel speeds move a
simulated pose (exact unicycle over wall-clock time) and its step counters; a camera callback
renders the 160x120 frames from that pose. One client at a time, as the firmware accepts.

Faults can be injected (:meth:`SimulatedEpuck2.inject`): ``"close"`` the connection,
``"stall"`` (stop sending, keep reading), ``"garbage"`` (bytes that are no packet, then stall)
and ``"short"`` (an image packet cut short, then stall). Unlike the firmware, which applies a
malformed command as it comes, the simulation records and ignores packets without the 0x80 id.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from typing import Literal

import cv2
import numpy as np

from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.epuck2_packets import (
    COMMAND_BYTES,
    COMMAND_ID,
    EMPTY_ID,
    HEIGHT,
    IMAGE_ID,
    MAX_STEPS,
    REQUEST_IMAGE,
    REQUEST_SENSORS,
    SENSORS_ID,
    WIDTH,
    Command2,
    decode_command,
    sensors_bytes,
)
from hbvs.robot.epuck_sim import rgb565_bytes

Fault = Literal["close", "stall", "garbage", "short"]


class SimulatedEpuck2:
    """The e-puck2 WiFi firmware's behaviour on ``127.0.0.1:port``.

    Parameters
    ----------
    start : Pose
        Initial pose.
    robot : DiffDrive
        Geometry that turns wheel speeds into motion.
    camera : callable, optional
        ``camera(pose) -> BGR image`` (resized to 160x120); a grey frame without one.
    port : int
        TCP port; 0 picks a free one (read :attr:`port`).
    period_s : float
        Time between two cycles of the stream, seconds.
    """

    def __init__(
        self,
        start: Pose | None = None,
        robot: DiffDrive | None = None,
        camera: Callable[[Pose], np.ndarray] | None = None,
        port: int = 0,
        period_s: float = 0.05,
    ) -> None:
        self.robot = robot or DiffDrive.epuck2()
        self.camera = camera
        self.period_s = period_s
        self.received: list[tuple[float, bytes]] = []  # every packet, with its time.monotonic()
        self.sent_counts = {IMAGE_ID: 0, SENSORS_ID: 0, EMPTY_ID: 0}
        self.connections = 0
        self.speed = (0, 0)
        self._steps = [0.0, 0.0]
        self._pose = start if start is not None else Pose(0.0, 0.0, 0.0)
        self._since = time.monotonic()
        self._lock = threading.Lock()
        self._fault: Fault | None = None
        self._running = True
        self._server = socket.create_server(("127.0.0.1", port))
        self._server.settimeout(0.1)
        self.port = self._server.getsockname()[1]
        self._thread = threading.Thread(target=self._serve, name="simulated-epuck2", daemon=True)
        self._thread.start()

    @property
    def address(self) -> str:
        """``127.0.0.1:PORT``, as ``--robot epuck2:`` takes it."""
        return f"127.0.0.1:{self.port}"

    # --- state ----------------------------------------------------------------------------

    def _advance(self) -> None:
        now = time.monotonic()
        dt = now - self._since
        v, w = self.robot.from_steps(*self.speed)
        self._pose = integrate_unicycle(self._pose, v, w, dt)
        self._steps = [self._steps[0] + self.speed[0] * dt, self._steps[1] + self.speed[1] * dt]
        self._since = now

    @property
    def pose(self) -> Pose:
        """The simulated pose now."""
        with self._lock:
            self._advance()
            return self._pose

    @property
    def steps(self) -> tuple[int, int]:
        """The wheel step counters now (whole steps, not wrapped)."""
        with self._lock:
            self._advance()
            return int(self._steps[0]), int(self._steps[1])

    def commands(self) -> list[Command2]:
        """Every command packet received, decoded (packets without the 0x80 id left out)."""
        return [decode_command(p) for _, p in self.received if p[:1] == bytes([COMMAND_ID])]

    def inject(self, fault: Fault | None) -> None:
        """Make the next cycle misbehave (``None`` goes back to normal)."""
        self._fault = fault

    def _apply(self, packet: bytes) -> int:
        """Take a command's speeds (clamped as the firmware does); returns its request."""
        c = decode_command(packet)
        with self._lock:
            self._advance()
            self.speed = tuple(max(-MAX_STEPS, min(MAX_STEPS, s)) for s in (c.left, c.right))
        return c.request

    # --- the stream -----------------------------------------------------------------------

    def _read_commands(
        self, conn: socket.socket, buf: bytearray, block: bool
    ) -> tuple[list[bytes], bool]:
        """Read what ``conn`` has; record the whole packets. Returns them and whether at EOF."""
        conn.settimeout(self.period_s if block else 0.0)
        eof = False
        try:
            while data := conn.recv(4096):
                buf += data
                if block:
                    break
            else:
                eof = True
        except (BlockingIOError, TimeoutError):
            pass
        except OSError:
            eof = True
        packets = []
        while len(buf) >= COMMAND_BYTES:
            packets.append(bytes(buf[:COMMAND_BYTES]))
            self.received.append((time.monotonic(), packets[-1]))
            del buf[:COMMAND_BYTES]
        return packets, eof

    def _frame(self) -> bytes:
        pose = self.pose
        if self.camera is None:
            img = np.full((HEIGHT, WIDTH, 3), 128, np.uint8)
        else:
            img = self.camera(pose)
            if img.ndim == 2:
                img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
            if img.shape[:2] != (HEIGHT, WIDTH):
                img = cv2.resize(img, (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA)
        return bytes([IMAGE_ID]) + rgb565_bytes(img)

    def _cycle(self, request: int) -> bytes:
        """What one cycle sends for a request (as the firmware: image first, then sensors)."""
        out = b""
        if request & REQUEST_IMAGE:
            out += self._frame()
            self.sent_counts[IMAGE_ID] += 1
        if request & REQUEST_SENSORS:
            out += bytes([SENSORS_ID]) + sensors_bytes(*self.steps)
            self.sent_counts[SENSORS_ID] += 1
        if not request & (REQUEST_IMAGE | REQUEST_SENSORS):
            out = bytes([EMPTY_ID])
            self.sent_counts[EMPTY_ID] += 1
        return out

    def _faulty(self, fault: Fault) -> bytes:
        """What a fault sends once before the stream stalls."""
        self._fault = "stall"
        if fault == "garbage":
            return bytes([0x7F, 0x00, 0xFF, 0x42]) * 8
        return bytes([IMAGE_ID]) + bytes(1000)  # "short"

    def _session(self, conn: socket.socket) -> None:
        """Serve one client until it leaves, a fault closes it, or the simulation ends."""
        buf = bytearray()
        request: int | None = None  # nothing is sent before the first valid command
        while self._running:
            packets, eof = self._read_commands(conn, buf, block=request is None)
            commands = [p for p in packets if p[0] == COMMAND_ID]
            if commands:
                request = self._apply(commands[-1])  # the newest; older ones only recorded
            if eof:
                return  # the client left: the wheels keep their speeds, as on the robot
            if request is None:
                continue
            fault = self._fault
            if fault == "close":
                return
            try:
                if fault is None:
                    conn.sendall(self._cycle(request))
                elif fault != "stall":
                    conn.sendall(self._faulty(fault))
            except OSError:
                return
            time.sleep(self.period_s)

    def _serve(self) -> None:
        while self._running:
            try:
                conn, _ = self._server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            self.connections += 1
            with conn:
                self._session(conn)
            if self._fault == "close":
                self._fault = None

    def close(self) -> None:
        """Stop serving and release the port."""
        self._running = False
        self._server.close()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> SimulatedEpuck2:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
