"""The packets of the e-puck2's WiFi protocol (see :mod:`hbvs.robot.epuck2` for the sources).

PC to robot: the 21-byte command (``0x80``, request, settings, left and right wheel speed as
int16 little-endian steps/s, LED bits, 12 RGB bytes, sound). Robot to PC: ``0x01`` + 38,400
bytes of 160x120 RGB565 (big-endian pixels), ``0x02`` + 104 bytes of sensors (little-endian:
wheel step counters int16 at 79-80 and 81-82, battery ADC at 83-84, micro-SD state at 85,
selector at 89), or ``0x03`` alone.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from hbvs.core.errors import RobotError

DEFAULT_PORT = 1000
COMMAND_ID, IMAGE_ID, SENSORS_ID, EMPTY_ID = 0x80, 0x01, 0x02, 0x03
COMMAND_BYTES, SENSORS_BYTES = 21, 104
WIDTH, HEIGHT = 160, 120
IMAGE_BYTES = WIDTH * HEIGHT * 2
REQUEST_IMAGE, REQUEST_SENSORS = 0x01, 0x02
#: The e-puck2 firmware's wheel speed limit, steps/s.
MAX_STEPS = 1100


def parse_address(text: str) -> tuple[str, int]:
    """``HOST[:PORT]`` (``[V6ADDR]:PORT`` for IPv6) -> ``(host, port)``; port 1000 by default."""
    host, sep, tail = text.rpartition(":")
    if not sep or "]" in tail or (":" in host and not host.endswith("]")):
        host, tail = text, str(DEFAULT_PORT)  # no port given
    host, port = host.strip("[]"), int(tail) if tail.isdigit() and len(tail) <= 5 else 0
    if not host or not 0 < port < 65536:
        raise RobotError(f"bad e-puck2 address {text[:80]!r}: use epuck2:HOST or epuck2:HOST:PORT")
    check_host(host, "e-puck2")
    return host, port


#: The longest host name DNS allows, and the longest label in it (RFC 1035), characters.
MAX_HOST, MAX_LABEL = 253, 63


def check_host(host: str, what: str) -> None:
    """Refuse a host name no resolver takes (too long, a label too long, not encodable), in one
    line, before any connection is tried.

    Raises
    ------
    RobotError
        The host name cannot be a host.
    """
    shown = host if len(host) <= 60 else host[:60] + "..."
    if ":" in host:  # an IPv6 address
        return
    if len(host) > MAX_HOST or any(len(label) > MAX_LABEL for label in host.split(".")):
        raise RobotError(
            f"bad {what} host {shown!r} ({len(host)} characters): a host name has at most "
            f"{MAX_HOST} characters, {MAX_LABEL} between dots"
        )
    try:
        host.encode("idna")
    except UnicodeError:
        raise RobotError(f"bad {what} host {shown!r}: not a host name") from None


def encode_command(left: int, right: int, request: int, settings: int = 0) -> bytes:
    """The 21-byte command packet: wheel speeds (steps/s), request bits, settings; LEDs off."""
    if not (0 <= request <= 3 and 0 <= settings <= 7):
        raise ValueError(f"request {request} or settings {settings} out of range")
    return struct.pack("<BBBhh", COMMAND_ID, request, settings, left, right) + bytes(14)


@dataclass(frozen=True)
class Sensors:
    """What hbvs uses of a sensor packet (``raw`` holds all 104 bytes)."""

    steps_left: int
    steps_right: int
    battery_raw: int
    selector: int
    raw: bytes

    def steps_since(self, earlier: Sensors) -> tuple[int, int]:
        """Steps each wheel made since an earlier packet (less than 32,768 either way)."""
        return (
            step_delta(earlier.steps_left, self.steps_left),
            step_delta(earlier.steps_right, self.steps_right),
        )


def decode_sensors(data: bytes, where: str) -> Sensors:
    """A 104-byte sensor packet, its values checked; :class:`RobotError` names ``where``."""
    if len(data) != SENSORS_BYTES:
        raise RobotError(f"the e-puck2 at {where} sent {len(data)} sensor bytes, not 104")
    left, right, battery = struct.unpack_from("<hhH", data, 79)
    sd, selector = data[85], data[89]
    if battery > 4095 or sd > 1 or selector > 15:
        raise RobotError(
            f"the e-puck2 at {where} sent sensor values out of range (battery {battery}, "
            f"micro-SD {sd}, selector {selector}): is it running the WiFi firmware?"
        )
    return Sensors(left, right, battery, selector, bytes(data))


def step_delta(a: int, b: int) -> int:
    """``b - a`` of two int16 step counters that may have wrapped around."""
    return (b - a + 0x8000) % 0x10000 - 0x8000


@dataclass(frozen=True)
class Command2:
    """A decoded command packet (speeds in steps/s)."""

    request: int
    settings: int
    left: int
    right: int
    leds: int
    rgb: bytes
    sound: int


def decode_command(data: bytes) -> Command2:
    """The fields of a 21-byte command packet (``ValueError`` if it is not one)."""
    if len(data) != COMMAND_BYTES or data[0] != COMMAND_ID:
        raise ValueError(f"not a command packet: {data[:4].hex()}... ({len(data)} bytes)")
    request, settings, left, right, leds = struct.unpack_from("<BBhhB", data, 1)
    return Command2(request, settings, left, right, leds, bytes(data[8:20]), data[20])


def sensors_bytes(
    steps_left: int, steps_right: int, battery_raw: int = 3800, selector: int = 15
) -> bytes:
    """A 104-byte sensor packet body with the given counters; the other sensors quiet."""
    data = bytearray(SENSORS_BYTES)
    data[36] = 25  # temperature, deg C
    struct.pack_into("<hhH", data, 79, _int16(steps_left), _int16(steps_right), battery_raw)
    data[89] = selector
    return bytes(data)


def _int16(n: int) -> int:
    return step_delta(0, n)
