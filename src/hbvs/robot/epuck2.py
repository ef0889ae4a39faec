"""The e-puck2 over WiFi: GCtronic's PC-side TCP protocol (selector 15, the WiFi firmwares).

What this module relies on, as GCtronic's sources show it (the ESP32 WiFi firmware's
``socket_e-puck2.c``, the main processor's ``main.c``, ``Asercom2.c`` and ``motors.c`` in
``e-puck2/e-puck2_main-processor``, and GCtronic's multi-robot Python example):

- The robot is the TCP server, port 1000. It sends nothing until it has a first command.
- PC to robot, 21 bytes: ``0x80``, request (bit 0 image stream, bit 1 sensor stream), settings
  (bit 0 calibrate IR, bit 1 obstacle avoidance, bit 2 steps instead of speeds), left and right
  wheel speed (int16 little-endian, steps/s of 1000 steps per wheel turn; the firmware clamps
  them to +-1100), LED bits, 12 RGB bytes (0-100), sound.
- Robot to PC, a **stream**, not one answer per command: every cycle the robot takes the newest
  command it has received (older queued ones are dropped; with none it reuses the last) and
  sends the image packet (``0x01`` + 38,400 bytes: 160x120 RGB565, big-endian pixels) then the
  sensor packet (``0x02`` + 104 bytes) as requested, or ``0x03`` alone when nothing is.
- The 160x120 image is the whole 640x480 sensor array subsampled by 4 both ways (no crop).
- Sensor packet (little-endian): wheel step counters int16 at 79-80 (left) and 81-82 (right),
  battery ADC (12 bits) at 83-84, micro-SD state (0 or 1) at 85, selector (0-15) at 89.
- The robot keeps its last wheel speeds until told otherwise: it has no command timeout.

So the link reads the stream in a thread of its own, validating every packet, and confirms a
stop from the step counters: unchanged over :data:`STILL_S` of packets sent after the stop (a
wheel slower than 1 / ``STILL_S`` steps/s would pass as still).
"""

from __future__ import annotations

import contextlib
import dataclasses
import socket
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from hbvs.core.errors import RobotError
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.epuck import EpuckDrive, clamp_steps, decode_rgb565
from hbvs.robot.epuck2_packets import (
    DEFAULT_PORT,
    EMPTY_ID,
    HEIGHT,
    IMAGE_BYTES,
    IMAGE_ID,
    MAX_STEPS,
    REQUEST_IMAGE,
    REQUEST_SENSORS,
    SENSORS_BYTES,
    SENSORS_ID,
    WIDTH,
    Sensors,
    decode_sensors,
    encode_command,
)

#: Step counters unchanged for this long (seconds) confirm a stop.
STILL_S = 0.2
#: Sensor packets of this long (seconds) measure the wheel speeds.
MEASURE_S = 0.5


class Epuck2Link:
    """A TCP connection to an e-puck2 in WiFi mode.

    Parameters
    ----------
    host, port : str, int
        The robot's address (its IP is shown by the GCtronic monitor or the router).
    connect_timeout, read_timeout : float
        Seconds to wait for the connection, and for each piece of the robot's stream.
    stop_timeout : float
        Longest wait, seconds, for the step counters to confirm a stop.
    max_steps : int
        Wheel speeds are clamped to ``[-max_steps, max_steps]`` steps/s before they are sent.

    Raises
    ------
    RobotError
        The robot cannot be reached, or does not stream valid sensor packets.
    """

    def __init__(
        self,
        host: str,
        port: int = DEFAULT_PORT,
        *,
        connect_timeout: float = 5.0,
        read_timeout: float = 2.0,
        stop_timeout: float = 1.0,
        max_steps: int = MAX_STEPS,
    ) -> None:
        self.host, self.port, self.where = host, port, f"{host}:{port}"
        self.read_timeout, self.stop_timeout, self.max_steps = read_timeout, stop_timeout, max_steps
        self.closed = self.stop_confirmed = False
        self.measured_speed: tuple[int, int] | None = None
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._speeds = (0, 0)
        self._request = REQUEST_SENSORS
        self._moved = False  # a speed was sent since the last confirmed stop
        self._error: str | None = None
        self._sensors: deque[tuple[float, Sensors]] = deque(maxlen=64)
        self._image: tuple[int, bytes] | None = None
        self._image_taken = 0
        self._last_command_t = 0.0
        try:
            self._sock = socket.create_connection((host, port), timeout=connect_timeout)
        except OSError as exc:
            raise RobotError(
                f"cannot connect to the e-puck2 at {self.where}: {exc or 'timed out'}. Is it on, "
                "with the selector on 15 and its WiFi firmwares, and on this network?"
            ) from None
        self._sock.settimeout(read_timeout)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._reader = threading.Thread(target=self._read_loop, name="epuck2-link", daemon=True)
        self._reader.start()
        try:
            self._send_state()
            self._wait(lambda: bool(self._sensors), 2 * read_timeout, "sensor packet")
        except RobotError:
            self.stop()
            self._shutdown()
            raise

    # --- the robot's stream ---------------------------------------------------------------

    def _recv(self, n: int, what: str) -> bytes:
        buf, got = bytearray(n), 0
        while got < n:
            part = f" in {what} ({got} of {n} bytes)" if got else ""
            try:
                k = self._sock.recv_into(memoryview(buf)[got:], n - got)
            except TimeoutError:
                sent = f"sent nothing for {self.read_timeout:g} s{part}"
                raise RobotError(f"the e-puck2 at {self.where} {sent}") from None
            except OSError as exc:
                raise self._lost(exc) from None
            if k == 0:
                raise RobotError(f"the e-puck2 at {self.where} closed the connection{part}")
            got += k
        return bytes(buf)

    def _read_loop(self) -> None:
        try:
            while not self.closed:
                head = self._recv(1, "a packet")[0]
                if head == IMAGE_ID:
                    body = self._recv(IMAGE_BYTES, "an image packet")
                    with self._cond:
                        seq = self._image[0] + 1 if self._image else 1
                        self._image = (seq, body)
                        self._cond.notify_all()
                elif head == SENSORS_ID:
                    s = decode_sensors(self._recv(SENSORS_BYTES, "a sensor packet"), self.where)
                    with self._cond:
                        self._sensors.append((time.monotonic(), s))
                        self._cond.notify_all()
                elif head != EMPTY_ID:
                    raise RobotError(
                        f"the e-puck2 at {self.where} sent an unknown packet id 0x{head:02x} "
                        "(is it running GCtronic's WiFi firmware, selector 15?)"
                    )
        except Exception as exc:  # a RobotError, or a bug: either way the stream is over
            link = f"the link to the e-puck2 at {self.where}"
            text = str(exc) if isinstance(exc, RobotError) else f"{link} failed: {exc!r}"
            with self._cond:
                self._error = f"{link} is closed" if self.closed else text
                self._cond.notify_all()

    def _wait(self, ready: Callable[[], bool], timeout: float, what: str) -> None:
        """Wait until ``ready()`` (under the lock); :class:`RobotError` on a fault or time-out."""
        with self._cond:
            ok = self._cond.wait_for(lambda: ready() or self._error is not None, timeout)
            if self._error is not None:
                raise RobotError(self._error)
            if not ok:
                raise RobotError(f"the e-puck2 at {self.where} sent no {what} within {timeout:g} s")

    # --- commands -------------------------------------------------------------------------

    def _send_state(self) -> None:
        """Send the current speeds and request as one command packet."""
        if self.closed:
            raise RobotError(f"the link to the e-puck2 at {self.where} is closed")
        with self._send_lock:
            packet = encode_command(*self._speeds, self._request)
            try:
                self._sock.sendall(packet)
            except OSError as exc:
                with self._cond:
                    self._error = self._error or str(self._lost(exc))
                raise self._lost(exc) from None
            self._last_command_t = time.monotonic()

    def _lost(self, exc: OSError) -> RobotError:
        return RobotError(f"the link to the e-puck2 at {self.where} was lost: {exc or 'timed out'}")

    def _check(self) -> None:
        if self._error is not None:
            raise RobotError(self._error)

    def clamp(self, steps: float) -> int:
        """Round and clamp a wheel speed to the firmware's limit, steps/s (``clamp_steps``)."""
        return clamp_steps(steps, self.max_steps, f"the e-puck2 at {self.where}")

    def set_speed(self, left: float, right: float) -> tuple[int, int]:
        """Set the wheel speeds (steps/s, clamped); returns what was sent."""
        self._check()
        self._speeds = (self.clamp(left), self.clamp(right))
        self._moved = True
        self._send_state()
        return self._speeds

    def get_speed(self) -> tuple[int, int]:
        """The wheel speeds sent (steps/s), once the step counters show the wheels turn so.

        The protocol reports wheel positions, not speeds: they are fitted (least squares) to the
        sensor packets of :data:`MEASURE_S` after the last command (the first one left out: its
        cycle may have begun before the command) and must agree within 10 steps/s + 15 %.

        Raises
        ------
        RobotError
            No such packets in time, or wheels that do not turn as commanded.
        """
        self._check()
        since, sent = self._last_command_t, self._speeds

        def span() -> list[tuple[float, Sensors]]:
            return [p for p in self._sensors if p[0] > since][1:]

        def enough() -> bool:
            s = span()
            return len(s) >= 2 and s[-1][0] - s[0][0] >= MEASURE_S

        self._wait(enough, self.read_timeout + 2 * MEASURE_S, "sensor packets to measure speeds")
        with self._cond:
            packets = span()
        t0, a = packets[0]
        dt = [t - t0 for t, _ in packets]
        counts = [b.steps_since(a) for _, b in packets]
        slopes = np.polyfit(dt, np.array(counts, float), 1)[0]  # steps/s, least squares
        self.measured_speed = (round(float(slopes[0])), round(float(slopes[1])))
        off = [abs(m - s) - 0.15 * abs(s) for m, s in zip(self.measured_speed, sent, strict=True)]
        if max(off) > 10:
            raise RobotError(
                f"the e-puck2 at {self.where} was sent wheel speeds {sent} steps/s, but its "
                f"step counters show {self.measured_speed}"
            )
        return sent

    @property
    def sensors(self) -> Sensors | None:
        """The newest sensor packet."""
        with self._cond:
            return self._sensors[-1][1] if self._sensors else None

    def get_image(self) -> np.ndarray:
        """The next camera frame, 160x120 BGR (the first call switches the image stream on)."""
        self._check()
        if not self._request & REQUEST_IMAGE:
            self._request |= REQUEST_IMAGE
            self._send_state()
        self._wait(
            lambda: self._image is not None and self._image[0] > self._image_taken,
            2 * self.read_timeout,  # the reader's own time-out says more, and comes first
            "camera image",
        )
        with self._cond:
            assert self._image is not None
            self._image_taken, body = self._image
        return decode_rgb565(body, WIDTH, HEIGHT)

    def _still(self, since: float) -> bool:
        """Whether the step counters stayed put for :data:`STILL_S` after ``since``."""
        after = [(t, (s.steps_left, s.steps_right)) for t, s in self._sensors if t > since]
        if not after:
            return False
        t_end, last = after[-1]
        start = t_end
        for t, steps in reversed(after):
            if steps != last:
                break
            start = t
        return t_end - start >= STILL_S

    def stop(self) -> bool:
        """Send zero wheel speeds; whether the step counters confirm the stop. Never raises."""
        self._speeds = (0, 0)
        try:
            self._send_state()
        except RobotError:
            self.stop_confirmed = False
            return False
        if self._moved or not self.stop_confirmed:
            sent = self._last_command_t
            try:
                self._wait(lambda: self._still(sent), self.stop_timeout, "sign of a stop")
                self.stop_confirmed = True
            except RobotError:
                self.stop_confirmed = False
            self._moved = False
        return self.stop_confirmed

    def _shutdown(self) -> None:
        self.closed = True
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()
        self._reader.join(timeout=self.read_timeout + 1.0)

    def close(self) -> None:
        """Stop the robot, end its streams (request nothing) and close the connection."""
        if self.closed:
            return
        self.stop()
        self._request = 0
        with contextlib.suppress(RobotError):
            self._send_state()
        self._shutdown()


class Epuck2Drive(EpuckDrive):
    """The loop's drive for an e-puck2 over WiFi: ``(v, w)`` to wheel steps/s.

    The serial e-puck's drive over an :class:`Epuck2Link`, whose :meth:`~Epuck2Link.stop`
    never raises and says whether the step counters confirmed the stop.

    Parameters
    ----------
    link : Epuck2Link
        The TCP link.
    robot : DiffDrive
        Wheel geometry; its limit is lowered to the firmware's 1100 steps/s if above.
    """

    def __init__(self, link: Epuck2Link, robot: DiffDrive) -> None:
        limit = min(robot.max_steps_per_s, float(link.max_steps))
        super().__init__(link, dataclasses.replace(robot, max_steps_per_s=limit))  # type: ignore[arg-type]
