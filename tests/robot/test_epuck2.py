"""The e-puck2 WiFi driver against the simulated e-puck2 on 127.0.0.1: bytes, packets, stops."""

from __future__ import annotations

import socket
import struct
import time

import numpy as np
import pytest

from hbvs.cli import main
from hbvs.control.base import Command
from hbvs.core.errors import RobotError
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.robot import epuck2_sim
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.epuck2 import Epuck2Drive, Epuck2Link
from hbvs.robot.epuck2_packets import (
    decode_command,
    decode_sensors,
    encode_command,
    parse_address,
    sensors_bytes,
    step_delta,
)
from hbvs.robot.epuck2_sim import SimulatedEpuck2
from hbvs.robot.factory import open_robot
from hbvs.runtime.loop import LoopTiming, StopReason, run_loop

from ..support import one_line_error

#: The command packets of a stopped robot: 0x80, request (sensors 2, camera+sensors 3, none
#: 0), settings 0, both speeds 0, LEDs off, RGB off, no sound.
STOP_SENSORS = bytes.fromhex("80020000000000" + "00" * 14)
STOP_QUIET = bytes.fromhex("80000000000000" + "00" * 14)


@pytest.fixture
def sim():
    with SimulatedEpuck2(period_s=0.02) as s:
        yield s


def _link(sim: SimulatedEpuck2, **kw) -> Epuck2Link:
    kw.setdefault("read_timeout", 0.5)
    return Epuck2Link("127.0.0.1", sim.port, **kw)


def _eventually(cond, timeout=2.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


def _last_packet(sim: SimulatedEpuck2) -> bytes:
    return sim.received[-1][1]


def _one_line(exc: pytest.ExceptionInfo, address: str) -> str:
    text = str(exc.value)
    assert "\n" not in text and address in text, text
    return text


# --- packets ---------------------------------------------------------------------------------


def test_command_packet_bytes():
    assert encode_command(285, -491, 3) == (
        bytes([0x80, 0x03, 0x00]) + struct.pack("<hh", 285, -491) + bytes(14)
    )
    assert len(encode_command(0, 0, 0)) == 21
    assert encode_command(0, 0, 2) == STOP_SENSORS
    c = decode_command(encode_command(-1100, 1100, 1, 4))
    assert (c.request, c.settings, c.left, c.right, c.leds, c.sound) == (1, 4, -1100, 1100, 0, 0)
    with pytest.raises(ValueError):
        encode_command(0, 0, 4)


@pytest.mark.parametrize(
    ("text", "address"),
    [
        ("192.168.1.7", ("192.168.1.7", 1000)),
        ("robot.local:2000", ("robot.local", 2000)),
        ("[fe80::1]:1001", ("fe80::1", 1001)),
        ("fe80::1", ("fe80::1", 1000)),
    ],
)
def test_addresses(text, address):
    assert parse_address(text) == address


@pytest.mark.parametrize("text", ["", "host:", "host:port", "host:0", "host:70000"])
def test_bad_addresses(text):
    with pytest.raises(RobotError, match="bad e-puck2 address"):
        parse_address(text)


def test_sensor_packet_decodes_the_documented_offsets():
    raw = bytearray(104)
    struct.pack_into("<hhH", raw, 79, -5, 30000, 3712)  # steps left, right; battery
    raw[89] = 15  # selector
    s = decode_sensors(bytes(raw), "h:1")
    assert (s.steps_left, s.steps_right, s.battery_raw, s.selector) == (-5, 30000, 3712, 15)
    fake = decode_sensors(sensors_bytes(-5, 30000, 3712), "h:1")  # the simulation's encoder
    assert (fake.steps_left, fake.steps_right, fake.battery_raw) == (-5, 30000, 3712)
    assert step_delta(32760, -32766) == 10 and step_delta(5, -3) == -8


@pytest.mark.parametrize(
    ("offset", "value", "what"),
    [(84, 0x10, "battery 4096"), (85, 2, "micro-SD 2"), (89, 16, "selector 16")],
)
def test_sensor_values_out_of_range_are_refused(offset, value, what):
    raw = bytearray(sensors_bytes(0, 0, battery_raw=0))
    raw[offset] = value  # the battery's high byte is at 84
    with pytest.raises(RobotError, match=f"out of range .*{what}"):
        decode_sensors(bytes(raw), "h:1")
    with pytest.raises(RobotError, match="103 sensor bytes"):
        decode_sensors(bytes(103), "h:1")


def test_image_packet_is_big_endian_rgb565():
    """A test pattern through the link: each pixel decodes as the bits of its two bytes say."""
    rng = np.random.default_rng(7)
    pattern = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    pattern[:10, :10] = (0, 0, 255)  # red in BGR: RGB565 0xF800, sent as F8 00
    with SimulatedEpuck2(camera=lambda pose: pattern, period_s=0.02) as sim:
        frame = _link(sim).get_image()
    px = (
        (pattern[..., 2].astype(np.uint16) >> 3) << 11
        | (pattern[..., 1].astype(np.uint16) >> 2) << 5
        | pattern[..., 0].astype(np.uint16) >> 3
    )
    hi, lo = (px >> 8).astype(np.uint16), (px & 0xFF).astype(np.uint16)  # the wire's order
    word = hi << 8 | lo
    expected = np.dstack(
        [(word & 0x1F) * 255 // 31, ((word >> 5) & 0x3F) * 255 // 63, (word >> 11) * 255 // 31]
    )
    assert frame.shape == (120, 160, 3)
    assert (frame == expected).all()
    assert (frame[:10, :10] == (0, 0, 255)).all()


# --- the link against the simulated robot ----------------------------------------------------


def test_the_link_waits_for_sensors_and_starts_the_camera_on_demand(sim):
    link = _link(sim)
    assert link.sensors is not None and link.sensors.selector == 15
    assert sim.commands()[0] == decode_command(STOP_SENSORS)  # the first: sensors, speeds 0
    assert sim.sent_counts[1] == 0  # no images until asked
    assert link.get_image().shape == (120, 160, 3)
    assert sim.commands()[-1].request == 3
    link.close()
    assert _eventually(lambda: _last_packet(sim) == STOP_QUIET)  # speeds 0, streams off


@pytest.mark.slow
def test_speeds_are_clamped_measured_and_stopped(sim):
    link = _link(sim)
    assert link.set_speed(2500.4, -3000) == (1100, -1100)
    assert _eventually(lambda: sim.speed == (1100, -1100))
    assert link.set_speed(400, -250) == (400, -250)
    assert link.get_speed() == (400, -250)  # once the step counters agree
    left, right = link.measured_speed
    assert abs(left - 400) <= 30 and abs(right + 250) <= 30
    assert link.stop() is True and link.stop_confirmed
    assert sim.speed == (0, 0) and _last_packet(sim) == STOP_SENSORS
    steps = sim.steps
    time.sleep(0.1)
    assert sim.steps == steps


@pytest.mark.slow
def test_a_stop_the_counters_do_not_confirm_is_reported(sim, monkeypatch):
    """A robot whose wheels keep turning after the stop: stop() says so (and does not raise)."""
    link = _link(sim, stop_timeout=0.4)
    link.set_speed(300, 300)
    assert _eventually(lambda: sim.speed == (300, 300))
    monkeypatch.setattr(sim, "_apply", lambda packet: 2)  # the robot ignores every command
    assert link.stop() is False
    assert sim.speed == (300, 300)


@pytest.mark.slow
def test_wheels_that_do_not_turn_as_commanded_fail_the_speed_check(sim, monkeypatch):
    link = _link(sim)
    monkeypatch.setattr(sim, "_apply", lambda packet: 2)  # the wheels stay still
    link.set_speed(300, 300)
    with pytest.raises(RobotError, match=r"sent wheel speeds \(300, 300\).*show \(0, 0\)"):
        link.get_speed()


def test_drive_limits_and_commands(sim):
    drive = Epuck2Drive(_link(sim), DiffDrive.epuck2())
    v, _ = drive.limit(0.5, 0.0)
    assert v == pytest.approx(1100 * DiffDrive().metres_per_step)
    drive.apply(0.05, 0.5, 0.1)
    assert drive.sent == (285, 491)
    assert _eventually(lambda: sim.speed == (285, 491))
    assert drive.truth() is None
    drive.stop()
    assert sim.speed == (0, 0) and drive.sent == (0, 0)


def test_open_robot_gives_the_e_puck2_limit(sim):
    drive, link = open_robot(f"epuck2:{sim.address}", "ascii", 115200, DiffDrive.epuck1())
    try:
        assert isinstance(link, Epuck2Link) and drive.robot.max_steps_per_s == 1100
    finally:
        link.close()


@pytest.mark.slow
def test_hbvs_drive_sends_exactly_these_packets(sim, capsys):
    """``hbvs drive --v 0.03 --seconds 1``: 0.03 m/s is 232.9 steps/s on both wheels."""
    code = main(["drive", "--robot", f"epuck2:{sim.address}", "--v", "0.03", "--seconds", "1"])
    assert code == 0
    assert _eventually(lambda: _last_packet(sim) == STOP_QUIET)  # the close: speeds 0, no streams
    packets = [p for _, p in sim.received]
    moving = bytes.fromhex("800200e900e900" + "00" * 14)  # 233 = 0x00e9
    assert packets[0] == STOP_SENSORS
    assert packets[1] == moving
    assert all(p in (STOP_SENSORS, STOP_QUIET) for p in packets[2:])
    assert sim.speed == (0, 0)
    moved_s = sim.received[2][0] - sim.received[1][0]  # 1 s, plus measuring the speeds
    assert moved_s >= 1.0
    assert sim.pose.z == pytest.approx(0.03 * moved_s, abs=0.003)  # it drove while told to
    out = capsys.readouterr().out
    assert "wheels +233, +233 steps/s" in out and "stopped" in out


# --- every fault ends in one line, and with the robot stopped where the link allows ----------


def test_connection_refused():
    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]
    with pytest.raises(RobotError, match="cannot connect to the e-puck2") as exc:
        Epuck2Link("127.0.0.1", port)
    _one_line(exc, f"127.0.0.1:{port}")


def test_connection_refused_on_the_command_line(capsys):
    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]
    assert main(["drive", "--robot", f"epuck2:127.0.0.1:{port}", "--v", "0.1"]) == 1
    assert f"cannot connect to the e-puck2 at 127.0.0.1:{port}" in one_line_error(capsys)


def test_connect_timeout():
    """A server whose accept queue is full: the connection attempt times out."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(0)
        port = server.getsockname()[1]
        with socket.create_connection(("127.0.0.1", port)):  # fills the queue
            with pytest.raises(RobotError, match="timed out") as exc:
                Epuck2Link("127.0.0.1", port, connect_timeout=0.3)
    _one_line(exc, f"127.0.0.1:{port}")


def test_a_robot_that_never_answers(sim):
    sim.inject("stall")
    with pytest.raises(RobotError, match=r"sent nothing for 0\.3 s") as exc:
        Epuck2Link("127.0.0.1", sim.port, read_timeout=0.3)
    _one_line(exc, sim.address)
    assert _eventually(lambda: len(sim.received) >= 2)
    assert _last_packet(sim) == STOP_SENSORS and sim.speed == (0, 0)


@pytest.mark.parametrize(
    ("fault", "message", "stoppable"),
    [
        ("stall", r"sent nothing for 0\.3 s", True),
        ("garbage", "unknown packet id 0x7f", True),
        ("short", r"in an image packet \(1000 of 38400 bytes\)", True),
        ("close", "closed the connection", False),
    ],
)
def test_faults_mid_run(sim, fault, message, stoppable):
    link = _link(sim, read_timeout=0.3, stop_timeout=0.3)
    drive = Epuck2Drive(link, DiffDrive.epuck2())
    link.get_image()
    drive.apply(0.04, 0.0, 0.1)
    assert _eventually(lambda: sim.speed != (0, 0))
    sim.inject(fault)
    with pytest.raises(RobotError, match=message) as exc:
        for _ in range(50):
            link.get_image()
    _one_line(exc, sim.address)
    with pytest.raises(RobotError, match=message):
        drive.apply(0.04, 0.0, 0.1)  # every later command says what went wrong
    drive.stop()  # never raises
    assert link.stop() is False  # nothing left to confirm it with
    if stoppable:  # the socket still takes commands: the robot gets the stop
        assert _eventually(lambda: sim.speed == (0, 0))
        last = decode_command(_last_packet(sim))
        assert (last.left, last.right) == (0, 0)
    else:  # a robot that closed the link keeps its last speeds (as the firmware does)
        assert sim.speed != (0, 0)
    link.close()


def test_sensor_values_out_of_range_mid_run(sim, monkeypatch):
    link = _link(sim)
    link.set_speed(200, 200)
    monkeypatch.setattr(epuck2_sim, "sensors_bytes", lambda *a: bytes(89) + b"\x63" + bytes(14))
    with pytest.raises(RobotError, match="out of range") as exc:
        for _ in range(50):
            link.get_speed()
    _one_line(exc, sim.address)
    link.stop()
    assert _eventually(lambda: sim.speed == (0, 0))


class _Sensor:
    def measure(self, t: float) -> Measurement:
        return Measurement(t=t, valid=True, H=np.eye(3))


class _Controller:
    name = "const"
    telemetry_fields = ()

    def reset(self) -> None:
        pass

    def update(self, m: Measurement) -> Command:
        return Command(0.03, 0.2)


def test_a_link_lost_mid_loop_ends_the_run_robot_lost(sim):
    drive = Epuck2Drive(_link(sim, read_timeout=0.3), DiffDrive.epuck2())
    timing = LoopTiming(0.05, 0, 30, 1, realtime=True)
    sim_start = time.monotonic()

    class Faulting(_Sensor):
        def measure(self, t):
            if time.monotonic() - sim_start > 0.3:
                sim.inject("garbage")
            return super().measure(t)

    result = run_loop(Faulting(), _Controller(), drive, timing)
    assert result.stop_reason is StopReason.ROBOT_LOST
    assert sim.address in result.message
    assert _eventually(lambda: sim.speed == (0, 0))
    assert sim.pose != Pose(0.0, 0.0, 0.0)
