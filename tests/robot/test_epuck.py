"""The e-puck driver against a simulated e-puck on a pseudo-terminal: bytes, replies, stops."""

from __future__ import annotations

import struct
import time

import numpy as np
import pytest

from hbvs.control.base import Command, Status
from hbvs.core.errors import InputError, RobotError
from hbvs.core.measurement import Measurement
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.epuck import (
    EpuckDrive,
    EpuckLink,
    binary_command,
    decode_rgb565,
    encode_speed_binary,
)
from hbvs.robot.epuck_sim import SimulatedEpuck, rgb565_bytes
from hbvs.runtime.loop import LoopTiming, run_loop


@pytest.fixture
def sim():
    with SimulatedEpuck() as s:
        yield s


def _eventually(cond, timeout=1.0) -> bool:
    """Binary commands have no reply: give the simulated firmware a moment to take them."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


def _stopped(sim: SimulatedEpuck) -> bool:
    """The wheels stand still and the last motion request was a stop (a binary stop is
    followed by the ``-E`` that confirms it)."""

    def last_motion_is_a_stop() -> bool:
        motion = [r for r in list(sim.received) if r[:1] in (b"S", b"D", b"\xbc")]
        return bool(motion) and SimulatedEpuck.is_stop(motion[-1])

    return _eventually(lambda: sim.speed == (0, 0) and last_motion_is_a_stop())


def test_command_bytes_are_the_negated_letters():
    assert (
        binary_command("D") == 0xBC and binary_command("E") == 0xBB and binary_command("I") == 0xB7
    )
    assert encode_speed_binary(285, -491) == b"\xbc" + struct.pack("<hh", 285, -491) + b"\x00"


@pytest.mark.parametrize("protocol", ["ascii", "binary"])
def test_known_v_w_give_exactly_the_expected_commands(sim, protocol):
    robot = DiffDrive()
    drive = EpuckDrive(EpuckLink(sim.port, protocol), robot)
    carried = drive.apply(0.05, 0.5, 0.1)
    left, right = (round(s) for s in robot.to_steps(0.05, 0.5))
    assert (left, right) == (285, 491)
    assert carried == pytest.approx(robot.from_steps(285, 491))  # whole steps, as sent
    assert carried != (0.05, 0.5)
    expected = (
        f"D,{left},{right}\r".encode() if protocol == "ascii" else encode_speed_binary(left, right)
    )
    assert _eventually(lambda: bool(sim.received) and sim.received[-1] == expected)
    assert sim.speed == (285, 491)
    assert drive.link.get_speed() == (285, 491)
    drive.stop()
    assert _stopped(sim)


@pytest.mark.parametrize("protocol", ["ascii", "binary"])
def test_speeds_are_clamped_to_the_firmware_range(sim, protocol):
    link = EpuckLink(sim.port, protocol)
    assert link.set_speed(2500.4, -3000) == (1000, -1000)
    assert link.get_speed() == (1000, -1000)


def test_unknown_command_is_reported(sim):
    link = EpuckLink(sim.port, "ascii")
    with pytest.raises(RobotError, match="Command not found"):
        link._ascii("X,1", "x")


def test_missing_port_is_a_clear_error(tmp_path):
    with pytest.raises(RobotError, match="cannot open the e-puck's serial port"):
        EpuckLink(str(tmp_path / "rfcomm9"))


def test_camera_frames_decode(sim):
    img = np.zeros((8, 10, 3), np.uint8)
    img[..., 2] = 255  # red
    assert (decode_rgb565(rgb565_bytes(img), 10, 8) == img).all()
    link = EpuckLink(sim.port, "ascii")
    assert link.get_image().shape == (40, 40, 3)
    link.set_camera(mode=0, width=64, height=48, zoom=4)
    assert link.get_image().shape == (48, 64)
    with pytest.raises(RobotError, match="at most 4056"):
        link.set_camera(mode=1, width=64, height=48)


@pytest.mark.slow
def test_simulated_robot_moves_by_its_wheel_speeds(sim):
    link = EpuckLink(sim.port, "ascii")
    link.set_speed(500, 500)
    time.sleep(0.4)
    link.stop()
    z = sim.pose.z
    assert 0.4 * 0.0644 * 0.6 < z < 0.4 * 0.0644 * 1.6  # 500 steps/s = 0.0644 m/s


class _Sensor:
    def __init__(self, fail_at=None, exc=None, block_s=0.0):
        self.k = 0
        self.fail_at, self.exc, self.block_s = fail_at, exc, block_s

    def measure(self, t):
        self.k += 1
        if self.fail_at is not None and self.k > self.fail_at:
            if self.block_s:
                time.sleep(self.block_s)
            if self.exc is not None:
                raise self.exc
        return Measurement(t=t, valid=True, H=np.eye(3))


class _Controller:
    name = "const"
    telemetry_fields = ()

    def __init__(self, finish_at=None):
        self.k, self.finish_at = 0, finish_at

    def reset(self):
        self.k = 0

    def update(self, m):
        self.k += 1
        if self.finish_at and self.k >= self.finish_at:
            return Command.stop(Status.CONVERGED, "done")
        return Command(0.03, 0.2)


@pytest.mark.parametrize(
    ("sensor", "controller", "reason"),
    [
        (_Sensor(), _Controller(finish_at=4), "converged"),
        (_Sensor(fail_at=3, exc=KeyboardInterrupt()), _Controller(), "interrupted"),
        (_Sensor(fail_at=3, exc=InputError("no frame")), _Controller(), "camera lost"),
    ],
    ids=["normal end", "sigint", "camera lost"],
)
def test_the_robot_is_stopped_on_every_way_out(sim, sensor, controller, reason):
    drive = EpuckDrive(EpuckLink(sim.port, "binary"), DiffDrive())
    res = run_loop(sensor, controller, drive, LoopTiming(0.05, 0, 30, 1, realtime=True))
    assert res.stop_reason == reason
    assert _stopped(sim)


def test_an_exception_stops_the_robot(sim):
    drive = EpuckDrive(EpuckLink(sim.port, "ascii"), DiffDrive())
    with pytest.raises(ZeroDivisionError):
        run_loop(
            _Sensor(fail_at=2, exc=ZeroDivisionError()),
            _Controller(),
            drive,
            LoopTiming(0.05, 0, 30, 1, realtime=True),
        )
    assert _stopped(sim)


@pytest.mark.slow
def test_watchdog_stops_the_robot_when_the_camera_hangs(sim):
    """The stop must arrive while the sensor is still blocked, long before the loop ends."""
    import threading

    drive = EpuckDrive(EpuckLink(sim.port, "ascii"), DiffDrive())
    sensor = _Sensor(fail_at=3, exc=InputError("frozen"), block_s=2.0)
    timing = LoopTiming(0.05, 0, 30, 1, realtime=True, watchdog_s=0.3)
    results = []
    loop = threading.Thread(
        target=lambda: results.append(run_loop(sensor, _Controller(), drive, timing))
    )
    loop.start()
    try:
        assert _eventually(lambda: sim.speed != (0, 0))  # it drove first
        # the sensor blocks at about 0.15 s for 2 s; the watchdog fires about 0.3 s later
        time.sleep(1.0)
        assert loop.is_alive(), "the loop ended early: this test needs the sensor still blocked"
        assert sim.speed == (0, 0)
        assert b"S\r" in sim.received
    finally:
        loop.join()
    assert results[0].stop_reason == "camera lost" and results[0].watchdog_stops == 1


@pytest.mark.slow
def test_a_slow_loop_sleeping_its_slot_is_not_a_hang(sim):
    """At 2 Hz against a 0.3 s watchdog each step sleeps longer than the watchdog allows for a
    step's work: the sleep is the loop's own, the watchdog leaves it alone."""
    drive = EpuckDrive(EpuckLink(sim.port, "ascii"), DiffDrive())
    timing = LoopTiming(0.5, 0, 1.6, 1, realtime=True, watchdog_s=0.3)
    res = run_loop(_Sensor(), _Controller(), drive, timing)
    assert res.stop_reason == "time limit" and res.iterations == 4
    assert res.watchdog_stops == 0
    assert sim.received.count(b"S\r") == 1  # only the final stop


def test_port_that_vanishes_mid_run_ends_cleanly(sim):
    drive = EpuckDrive(EpuckLink(sim.port, "ascii"), DiffDrive())

    class Vanishing(_Sensor):
        def measure(self, t):
            if self.k == 3:
                sim.vanish()
            return super().measure(t)

    res = run_loop(Vanishing(), _Controller(), drive, LoopTiming(0.05, 0, 30, 1, realtime=True))
    assert res.stop_reason == "robot lost"
    assert "was lost" in res.message
