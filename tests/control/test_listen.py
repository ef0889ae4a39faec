"""Teaching by listening: the loop's command is what the robot is heard doing, and the drive
ends once it has stood still long enough after moving."""

from __future__ import annotations

from hbvs.control.base import Status
from hbvs.control.listen import ListenDriver
from hbvs.core.measurement import Measurement
from hbvs.robot.listening import ListeningDrive
from hbvs.route.heard import HeardMotion


def test_the_heard_motion_is_the_command_until_it_stands_still_long_enough():
    now = [0.0]
    heard = HeardMotion("commands", hold_s=1.0)
    driver = ListenDriver(heard, still_s=2.0, clock=lambda: now[0])
    m = Measurement.invalid(0.0, "teaching")
    first = driver.update(m)
    assert (first.v, first.w, first.status) == (0.0, 0.0, Status.RUNNING)
    assert "waiting" in first.message  # nothing heard: waiting is not the end
    now[0] = 30.0
    assert driver.update(m).status is Status.RUNNING  # never moved: no still time to count
    heard.command(30.0, 0.05, 0.2)
    now[0] = 30.1
    c = driver.update(m)
    assert (c.v, c.w, c.status) == (0.05, 0.2, Status.RUNNING)
    heard.command(31.0, 0.0, 0.0)
    now[0] = 32.9
    assert driver.update(m).status is Status.RUNNING  # still 1.9 s
    now[0] = 33.1
    end = driver.update(m)
    assert end.status is Status.CONVERGED and "standing still for 2 s" in end.message
    assert driver.summary_state() == {"messages_heard": 2, "heard": "commands"}


class RecordingDrive:
    def __init__(self):
        self.applied, self.stops = [], 0

    def apply(self, v, w, dt):
        self.applied.append((v, w))
        return v, w

    def stop(self):
        self.stops += 1


def test_a_listening_drive_publishes_nothing_and_stops_through_the_robot_s_drive():
    robot = RecordingDrive()
    drive = ListeningDrive(robot)
    assert drive.apply(0.3, -1.0, 0.1) == (0.3, -1.0)  # logged as heard
    assert drive.limit(float("nan"), 0.0) == (0.0, 0.0)
    assert robot.applied == []  # the teleop drives, not hbvs
    assert drive.commands is False  # so the loop's watchdog never stops the teleop's robot
    with drive:
        pass
    assert robot.stops == 1
