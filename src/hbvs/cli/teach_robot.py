"""``hbvs teach --robot ... --camera ...``: a route taught by driving a robot by hand."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import replace
from typing import Any

from hbvs.cli.common import EXIT_NOT_REACHED, check_stopped, recorders
from hbvs.cli.robot_args import ros2_options


class LiveFrames:
    """The loop's sensor while teaching on a robot: the camera's frames (see
    :class:`~hbvs.route.sensor.LiveGrab`), nothing measured (the teacher registers them).
    """

    def __init__(self, source: Any, camera: Any, loop_hz: float) -> None:
        from hbvs.route.sensor import LiveGrab

        self.grab = LiveGrab(source, camera, loop_hz)

    @property
    def frames(self) -> int:
        """Frames read so far."""
        return self.grab.frames

    def sense(self, t: float) -> Any:
        """The camera's latest frame."""
        from hbvs.core.measurement import Measurement
        from hbvs.runtime.step import Sight

        frame = self.grab(t)
        return Sight(Measurement.invalid(t, "teaching: driven by hand"), frame.image)

    def measure(self, t: float) -> Any:
        """Nothing is measured while teaching."""
        return self.sense(t).measurement


class HeardTeacher:
    """The teacher fed with the motion heard (``--listen``): each frame placed by the heard
    odometry or commands (:class:`~hbvs.route.heard.HeardMotion`); frames before anything
    was heard are left out (where the robot is is not known yet).
    """

    def __init__(
        self, teacher: Any, motion: Any, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.teacher = teacher
        self.motion = motion
        self.clock = clock

    def start(self, run: Any) -> None:
        """The run begins."""
        self.teacher.start(run)

    def step(self, step: Any) -> None:
        """One step: its frame, placed by the motion heard so far."""
        pose = self.motion.pose(self.clock())
        if pose is not None:
            self.teacher.see(step, pose)

    def close(self) -> None:
        """The route is written."""
        self.teacher.close()


def listen_target(args: argparse.Namespace, ros2: Any) -> tuple[str, str]:
    """``--listen``'s topic and what it carries: ``--listen-odom``'s odometry, else the
    robot's command topic (names checked here, before anything opens).
    """
    from hbvs.robot.ros2_topics import resolve

    if args.listen_odom is not None:
        return resolve(args.listen_odom, ros2.namespace), "odometry"
    return ros2.command_topic(args.robot), "commands"


def open_listener(target: tuple[str, str], stack: ExitStack, ros2: Any) -> Any:
    """Hear ``target`` (a topic and what it carries) on ``stack``."""
    from hbvs.route.heard import HeardMotion
    from hbvs.sources.ros2_motion import Ros2MotionListener

    topic, kind = target
    listener = Ros2MotionListener(topic, HeardMotion(kind), discover_s=min(ros2.wait_s, 5.0))
    stack.callback(listener.close)
    return listener


def listening(args: argparse.Namespace, listener: Any, teacher: Any, drive: Any) -> tuple:
    """``--listen``'s loop parts: the heard motion as the command, the teacher fed by it, a
    drive that publishes nothing (the robot's own stops it at the end).
    """
    from hbvs.control.listen import ListenDriver
    from hbvs.robot.listening import ListeningDrive

    motion = listener.motion
    print(
        f"listening to {listener.topic} ({motion.kind}): drive the robot; the teaching ends "
        f"once it stands still for {args.still:g} s, or on Ctrl-C",
        file=sys.stderr,
    )
    return ListenDriver(motion, args.still), HeardTeacher(teacher, motion), ListeningDrive(drive)


def check_robot_args(args: argparse.Namespace) -> None:
    """Usage errors of teaching on a robot, before anything opens."""
    from hbvs.robot.ros2_topics import is_ros2_spec

    if args.camera is None:
        args.usage_error("the following arguments are required with --robot: --camera")
    if args.listen and not is_ros2_spec(args.robot):
        args.usage_error("--listen hears a ROS 2 robot's driver: --robot ros2[:TOPIC]")


def teach_on_robot(args: argparse.Namespace, config: Any) -> int:
    """Drive the robot by hand (keys in this terminal), or hear another drive it
    (``--listen``), and keep the route; its exit status.
    """
    from hbvs.cli.robot_io import open_robot_safely, open_run_camera
    from hbvs.control.keyboard import HELP, KeyboardDriver
    from hbvs.record.driver import Run, execute
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.record.summary import RealOutcome, run_summary
    from hbvs.robot.ros2_topics import is_ros2_spec
    from hbvs.route.frame import teach_frame
    from hbvs.route.sensor import ImageRegistrar
    from hbvs.route.teach import Teacher
    from hbvs.runtime.loop import LoopTiming
    from hbvs.runtime.step import RunInfo
    from hbvs.sources.keyboard import TerminalKeys
    from hbvs.sources.ros2 import open_ros2_camera, run_camera

    check_robot_args(args)
    plan = OutputPlan.of(args, [args.config, args.calibration]).check()
    ros2 = ros2_options(args)
    target = listen_target(args, ros2) if args.listen else None
    timing = replace(LoopTiming.from_config(config.loop, realtime=True), duration_s=args.duration)
    with ExitStack() as stack:
        if not args.listen:  # no terminal: refused before the robot
            keys = stack.enter_context(TerminalKeys())
        ros2_source = None
        if is_ros2_spec(args.camera):
            ros2_source, camera = open_ros2_camera(args.calibration, args.camera, ros2)
            stack.callback(ros2_source.close)
        else:
            camera = run_camera(args.calibration, args.camera)
        run_dir = stack.enter_context(
            claim_run_dir(plan.out, "teach", plan.overwrite, **plan.reads)
        )
        drive, link = open_robot_safely(args, stack, ros2)
        listener = open_listener(target, stack, ros2) if target is not None else None
        source = open_run_camera(args, stack, ros2, drive, link, ros2_source)
        taught = {"kind": "robot", "robot": args.robot, "camera": str(args.camera)}
        if listener is not None:
            taught["listened"] = {"topic": listener.topic, "motion": listener.motion.kind}
        teacher = Teacher(
            run_dir.path,
            camera,
            config.route.keys,
            ImageRegistrar(camera, config.vision),
            timing.period_s,
            taught,
        )
        sensor = LiveFrames(source, camera, 1.0 / timing.period_s)
        frame = teach_frame(lambda: teacher.odometry, None)
        info = RunInfo(config, camera, None, simulated=False, frame=frame)
        if listener is not None:
            driver, seer, loop_drive = listening(args, listener, teacher, drive)
        else:
            driver = KeyboardDriver(keys.read, config.route.teach_speed_m_s, args.turn_rate)
            seer, loop_drive = teacher, drive
            print(HELP, file=sys.stderr)
        shown = [seer, *recorders(args)]
        run = Run(info, sensor, driver, loop_drive, timing, run_dir.path, False, shown)

        def summarise(result: Any, wall_s: float) -> Any:
            tally = getattr(source, "tally", None)  # a ROS 2 camera counts its frames
            counted = tally.totals() if tally is not None else None
            real = RealOutcome(None, sensor.frames, None, counted)
            summary = run_summary(result, driver, config, wall_s, real=real)
            route = teacher.route
            state = {
                **summary.state,
                "keys": len(teacher.keys),
                "length_m": route.length_m if route is not None else 0.0,
                "teach_time_s": teacher.t_end,
            }
            return replace(summary, state=state)

        summary = execute(run, summarise)
    return report(args, summary, run_dir.path, taught=teacher.route is not None)


def report(args: argparse.Namespace, summary: Any, folder: Any, taught: bool) -> int:
    """Say how the teaching ended (text, or ``--json``); its exit status."""
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        st = summary.state
        print(
            f"taught {st['keys']} keys over {st['length_m']:.2f} m in {st['teach_time_s']:.1f} s; "
            f"ended {summary.stop_reason}: {summary.message}"
        )
        print(f"route folder: {folder}")
    check_stopped(summary.robot_stop)
    if not taught:
        return EXIT_NOT_REACHED  # nothing taught: no route written
    return 0 if summary.converged else EXIT_NOT_REACHED
