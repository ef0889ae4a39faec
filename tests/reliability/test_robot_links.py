"""Robot links that answer wrongly: every malformed reply (short, garbage, out of range) in both
protocols is a RobotError naming the port; stops are confirmed and retried within a bound;
``hbvs drive`` refuses bad numbers before it opens the port, and fails (one line, exit 1) with
the robot stopped on a port that answers garbage."""

from __future__ import annotations

import math
import struct
import time

import numpy as np
import pytest

from hbvs.cli import main
from hbvs.control.base import Command
from hbvs.core.errors import RobotError
from hbvs.core.measurement import Measurement
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.epuck import EpuckDrive, EpuckLink
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.runtime.loop import LoopTiming, run_loop

from ..support import one_line_error

_E_BIN, _I_BIN, _D_BIN = b"\xbb", b"\xb7", b"\xbc"


def _answer(kind: bytes, replacement: bytes):
    """A reply filter: requests starting with ``kind`` are answered ``replacement``."""

    def reply(request: bytes, answer: bytes) -> bytes:
        return replacement if request.startswith(kind) else answer

    return reply


def _last_motion_is_a_stop(robot: SimulatedEpuck) -> bool:
    motion = [r for r in list(robot.received) if r[:1] in (b"S", b"D", _D_BIN)]
    return bool(motion) and SimulatedEpuck.is_stop(motion[-1])


def _stopped(robot: SimulatedEpuck, timeout: float = 2.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if robot.speed == (0, 0) and _last_motion_is_a_stop(robot):
            return True
        time.sleep(0.01)
    return False


# --- replies to reading the wheel speeds ----------------------------------------------------

MALFORMED_SPEEDS = {
    "ascii, no answer": ("ascii", b"", "did not answer in time"),
    "ascii, one value": ("ascii", b"e,12\r\n", "malformed wheel speeds"),
    "ascii, three values": ("ascii", b"e,1,2,3\r\n", "malformed wheel speeds"),
    "ascii, words": ("ascii", b"e,fast,slow\r\n", "malformed wheel speeds"),
    "ascii, a fraction": ("ascii", b"e,1.5,2\r\n", "malformed wheel speeds"),
    "ascii, too fast": ("ascii", b"e,5000,0\r\n", "malformed wheel speeds"),
    "ascii, too fast backwards": ("ascii", b"e,0,-1001\r\n", "malformed wheel speeds"),
    "ascii, another letter": ("ascii", b"x,1,2\r\n", "unexpected answer"),
    "ascii, a longer word": ("ascii", b"echo,1,2\r\n", "unexpected answer"),
    "ascii, binary noise": ("ascii", b"\xff\xfe\x00\x01\r\n", "unexpected answer"),
    "ascii, no end of line": ("ascii", b"e,12,13", "does not end in CR LF"),
    "ascii, an endless line": ("ascii", b"e," + b"7" * 400, "does not end in CR LF"),
    "ascii, unknown command": ("ascii", b"z,Command not found\r\n", "did not know the command"),
    "binary, no answer": ("binary", b"", "did not answer in time"),
    "binary, two of four bytes": ("binary", b"\x01\x00", "short answer"),
    "binary, three of four bytes": ("binary", b"\x01\x00\x02", "short answer"),
    "binary, garbage speeds": ("binary", struct.pack("<hh", -32224, -708), "malformed wheel"),
    "binary, one wheel too fast": ("binary", struct.pack("<hh", 10, 1001), "malformed wheel"),
    "binary, the other too fast": ("binary", struct.pack("<hh", -1001, 0), "malformed wheel"),
}


@pytest.mark.parametrize("case", MALFORMED_SPEEDS, ids=list(MALFORMED_SPEEDS))
def test_a_malformed_speed_reply_is_a_robot_error_naming_the_port(case):
    protocol, garbage, words = MALFORMED_SPEEDS[case]
    kind = b"E" if protocol == "ascii" else _E_BIN
    with SimulatedEpuck(reply=_answer(kind, garbage)) as robot:
        link = EpuckLink(robot.port, protocol, timeout=0.2)
        with pytest.raises(RobotError, match=words) as err:
            link.get_speed()
        assert robot.port in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("garbage", "words"),
    [
        (b"q\r\n", "unexpected answer"),
        (b"dd\r\n", "unexpected answer"),
        (b"", "did not answer in time"),
        (b"d", "does not end in CR LF"),
    ],
    ids=["another letter", "doubled", "silence", "no end of line"],
)
def test_a_malformed_answer_to_a_speed_command_is_a_robot_error(garbage, words):
    with SimulatedEpuck(reply=_answer(b"D", garbage)) as robot:
        link = EpuckLink(robot.port, "ascii", timeout=0.2)
        with pytest.raises(RobotError, match=words) as err:
            link.set_speed(100, 100)
        assert robot.port in str(err.value)


@pytest.mark.parametrize(
    ("header", "words"),
    [
        (bytes([7, 40, 40]), "malformed image header"),
        (bytes([1, 255, 255]), "malformed image header"),
        (bytes([0, 0, 40]), "malformed image header"),
        (bytes([1, 40, 40]) + b"\x00" * 10, "short image"),
        (b"\x01", "short answer"),
    ],
    ids=["unknown mode", "too large", "no width", "short body", "short header"],
)
def test_a_malformed_image_is_a_robot_error(header, words):
    with SimulatedEpuck(reply=_answer(_I_BIN, header)) as robot:
        link = EpuckLink(robot.port, "binary", timeout=0.2)
        with pytest.raises(RobotError, match=words) as err:
            link.get_image()
        assert robot.port in str(err.value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, "fast", None])
def test_a_wheel_speed_that_is_not_a_finite_number_is_never_sent(value):
    with SimulatedEpuck() as robot:
        link = EpuckLink(robot.port, "binary")
        with pytest.raises(RobotError, match="not a finite number"):
            link.set_speed(value, 100)
        time.sleep(0.1)
        assert robot.received == []


# --- stops --------------------------------------------------------------------------------


@pytest.mark.slow
def test_an_unanswered_ascii_stop_is_retried_for_a_bounded_time():
    with SimulatedEpuck(reply=_answer(b"S", b"")) as robot:
        link = EpuckLink(robot.port, "ascii", timeout=0.1, stop_timeout=0.5)
        started = time.monotonic()
        assert link.stop() is False
        assert time.monotonic() - started < 5.0  # bounded (0.5 s and one reply timeout)
        assert sum(r == b"S\r" for r in robot.received) >= 2  # it was sent again
        assert robot.speed == (0, 0)  # the robot did take it


def test_a_stale_answer_before_the_stops_answer_is_retried_until_confirmed():
    answers = iter([b"d\r\n"])  # a late answer to an earlier speed command, then the real one

    def reply(request: bytes, answer: bytes) -> bytes:
        return next(answers, answer) if request == b"S\r" else answer

    with SimulatedEpuck(reply=reply) as robot:
        link = EpuckLink(robot.port, "ascii", timeout=0.2)
        link.set_speed(300, 300)
        assert link.stop() is True
        assert robot.received.count(b"S\r") == 2


@pytest.mark.slow
@pytest.mark.parametrize(
    "readback",
    [struct.pack("<hh", 300, 300), b"\x00\x00", struct.pack("<hh", -32224, -708)],
    ids=["still moving", "short", "garbage"],
)
def test_a_binary_stop_is_confirmed_by_reading_the_speeds_back(readback):
    with SimulatedEpuck(reply=_answer(_E_BIN, readback)) as robot:
        link = EpuckLink(robot.port, "binary", timeout=0.1, stop_timeout=0.4)
        assert link.stop() is False
        stops = [r for r in robot.received if SimulatedEpuck.is_stop(r)]
        assert len(stops) >= 2 and robot.speed == (0, 0)
    with SimulatedEpuck() as robot:
        assert EpuckLink(robot.port, "binary").stop() is True


def test_a_stop_on_a_lost_link_returns_at_once():
    with SimulatedEpuck() as robot:
        link = EpuckLink(robot.port, "ascii")
        robot.vanish()
        with pytest.raises(RobotError, match="lost"):
            link.set_speed(10, 10)
        started = time.monotonic()
        assert link.stop() is False
        assert time.monotonic() - started < 0.5


def test_a_malformed_reply_mid_run_ends_it_with_robot_lost_and_the_port():
    """The third speed command is answered garbage: the run ends, the robot is stopped."""
    count = {"D": 0}

    def reply(request: bytes, answer: bytes) -> bytes:
        if request.startswith(b"D"):
            count["D"] += 1
            return b"#%&\r\n" if count["D"] == 3 else answer
        return answer

    class Sensor:
        def measure(self, t):
            return Measurement(t=t, valid=True, H=np.eye(3))

    class Controller:
        name, telemetry_fields = "const", ()

        def reset(self):
            pass

        def update(self, m):
            return Command(0.03, 0.2)

    with SimulatedEpuck(reply=reply) as robot:
        drive = EpuckDrive(EpuckLink(robot.port, "ascii"), DiffDrive())
        res = run_loop(Sensor(), Controller(), drive, LoopTiming(0.05, 0, 30, 1, realtime=True))
        assert res.stop_reason == "robot lost"
        assert robot.port in res.message and "unexpected answer" in res.message
        assert res.robot_stop == "confirmed"
        assert _stopped(robot)


# --- hbvs drive -----------------------------------------------------------------------------

BAD_NUMBERS = [
    ("--v", "nan"),
    ("--v", "inf"),
    ("--v", "-inf"),
    ("--v", "1e300"),
    ("--v", "2.5"),
    ("--v", "-3"),
    ("--v", "fast"),
    ("--v", ""),
    ("--w", "nan"),
    ("--w", "inf"),
    ("--w", "1e9"),
    ("--w", "-21"),
    ("--w", "0x10"),
    ("--seconds", "0"),
    ("--seconds", "-1"),
    ("--seconds", "nan"),
    ("--seconds", "inf"),
    ("--seconds", "61"),
    ("--seconds", "1e12"),
    ("--seconds", "a while"),
]


@pytest.mark.parametrize(("flag", "value"), BAD_NUMBERS, ids=[f"{f} {v!r}" for f, v in BAD_NUMBERS])
def test_drive_refuses_bad_numbers_before_it_opens_the_port(capsys, flag, value):
    with SimulatedEpuck(welcome=False) as robot:
        with pytest.raises(SystemExit) as ex:
            main(["drive", "--robot", f"epuck:{robot.port}", f"{flag}={value}"])
        assert ex.value.code == 2
        line = one_line_error(capsys)
        assert flag in line and "hbvs drive" in line
        time.sleep(0.1)
        assert robot.received == []  # the port was not even opened


def test_drive_documents_its_bounds(capsys):
    with pytest.raises(SystemExit):
        main(["drive", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "at most 2 either way" in text and "at most 20 either way" in text
    assert "at most 60" in text


GARBAGE_PORTS = {
    "binary, garbage speeds": ("binary", _answer(_E_BIN, struct.pack("<hh", -32224, -708))),
    "binary, speeds it was not sent": ("binary", _answer(_E_BIN, struct.pack("<hh", 5, 5))),
    "binary, short answer": ("binary", _answer(_E_BIN, b"\x05")),
    "binary, silence": ("binary", _answer(_E_BIN, b"")),
    "ascii, garbage speeds": ("ascii", _answer(b"E", b"e,99999,1\r\n")),
    "ascii, speeds it was not sent": ("ascii", _answer(b"E", b"e,5,5\r\n")),
    "ascii, noise for the speed command": ("ascii", _answer(b"D", b"\x8f\x00garbage\r\n")),
    "ascii, silence for the speed command": ("ascii", _answer(b"D", b"")),
    "ascii, the stop unconfirmed": ("ascii", _answer(b"S", b"x\r\n")),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", GARBAGE_PORTS, ids=list(GARBAGE_PORTS))
def test_drive_fails_on_a_port_that_answers_garbage_with_the_robot_stopped(capsys, case):
    protocol, reply = GARBAGE_PORTS[case]
    with SimulatedEpuck(reply=reply) as robot:
        args = ["--robot", f"epuck:{robot.port}", "--protocol", protocol, "--v", "0.05"]
        code = main(["drive", *args, "--seconds", "0.2"])
        assert code == 1
        assert robot.port in one_line_error(capsys)
        assert _stopped(robot)
