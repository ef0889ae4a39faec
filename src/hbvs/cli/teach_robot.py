"""``hbvs teach --robot ... --camera ...``: a route taught by driving a robot by hand."""

from __future__ import annotations

import argparse
import json
import sys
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


def teach_on_robot(args: argparse.Namespace, config: Any) -> int:
    """Drive the robot by hand (keys in this terminal) and keep the route; its exit status."""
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

    if args.camera is None:
        args.usage_error("the following arguments are required with --robot: --camera")
    plan = OutputPlan.of(args, [args.config, args.calibration]).check()
    ros2 = ros2_options(args)
    timing = replace(LoopTiming.from_config(config.loop, realtime=True), duration_s=args.duration)
    with ExitStack() as stack:
        keys = stack.enter_context(TerminalKeys())  # no terminal: refused before the robot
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
        source = open_run_camera(args, stack, ros2, drive, link, ros2_source)
        taught = {"kind": "robot", "robot": args.robot, "camera": str(args.camera)}
        teacher = Teacher(
            run_dir.path,
            camera,
            config.route.keys,
            ImageRegistrar(camera, config.vision),
            timing.period_s,
            taught,
        )
        driver = KeyboardDriver(keys.read, config.route.teach_speed_m_s, args.turn_rate)
        sensor = LiveFrames(source, camera, 1.0 / timing.period_s)
        print(HELP, file=sys.stderr)
        frame = teach_frame(lambda: teacher.odometry, None)
        info = RunInfo(config, camera, None, simulated=False, frame=frame)
        shown = [teacher, *recorders(args)]
        run = Run(info, sensor, driver, drive, timing, run_dir.path, False, shown)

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
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        st = summary.state
        print(
            f"taught {st['keys']} keys over {st['length_m']:.2f} m in {st['teach_time_s']:.1f} s; "
            f"ended {summary.stop_reason}: {summary.message}"
        )
        print(f"route folder: {run_dir.path}")
    check_stopped(summary.robot_stop)
    if teacher.route is None:
        return EXIT_NOT_REACHED  # nothing taught: no route written
    return 0 if summary.converged else EXIT_NOT_REACHED
