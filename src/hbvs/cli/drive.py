"""``hbvs drive``: move the robot for a moment, then stop it (a link check).

The numbers are checked before the port is opened: ``--v`` within +-:data:`MAX_V_M_S` m/s,
``--w`` within +-:data:`MAX_W_RAD_S` rad/s, ``--seconds`` in (0, :data:`MAX_SECONDS`] (finite
numbers; anything else is a usage error, exit 2). The command is then limited to the wheels.
On a robot that answers (the e-puck), the wheel speeds it reports must be the ones sent: any
other answer is a fault (exit 1), and the robot is stopped whatever happens.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from hbvs.cli.robot_args import robot_model, robot_options, ros2_options

#: Largest ``--v`` (either sign), m/s: beyond any wheeled robot's link check.
MAX_V_M_S = 2.0
#: Largest ``--w`` (either sign), rad/s.
MAX_W_RAD_S = 20.0
#: Longest ``--seconds``.
MAX_SECONDS = 60.0


def bounded(low: float, high: float, *, open_low: bool = False) -> Any:
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` with ``open_low``)."""

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        above = value > low if open_low else value >= low
        if not (math.isfinite(value) and above and value <= high):
            side = "(" if open_low else "["
            raise argparse.ArgumentTypeError(
                f"must be a finite number in {side}{low:g}, {high:g}], got {text!r}"
            )
        return value

    return convert


def add_parser(sub: Any) -> None:
    """Register ``drive`` and its options."""
    dr = sub.add_parser("drive", help="drive the robot for a few seconds, then stop (link check)")
    robot_options(dr)
    dr.add_argument(
        "--v",
        type=bounded(-MAX_V_M_S, MAX_V_M_S),
        help=f"linear speed, m/s (at most {MAX_V_M_S:g} either way; --v 0 checks the link "
        "without moving)",
    )
    dr.add_argument(
        "--w",
        type=bounded(-MAX_W_RAD_S, MAX_W_RAD_S),
        help=f"turn rate, rad/s, left positive (at most {MAX_W_RAD_S:g} either way)",
    )
    dr.add_argument(
        "--seconds",
        type=bounded(0.0, MAX_SECONDS, open_low=True),
        default=1.0,
        help=f"how long to drive (at most {MAX_SECONDS:g})",
    )
    dr.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``hbvs drive``: move the robot for a while, then stop it."""
    import time

    from hbvs.core.errors import RobotError
    from hbvs.robot.factory import open_robot
    from hbvs.runtime.shutdown import stop_on_signal, stop_robot

    if args.v is None and args.w is None:  # before any port is opened
        print(
            "hbvs drive: error: give a speed, --v (m/s) and/or --w (rad/s); --v 0 checks the "
            "link without moving (see 'hbvs drive --help')",
            file=sys.stderr,
        )
        return 2
    args.v = 0.0 if args.v is None else args.v
    args.w = 0.0 if args.w is None else args.w
    robot = robot_model(args)
    spec = ros2_options(args).robot_spec(args.robot)
    drive, link = open_robot(spec, args.protocol, args.baud, robot)
    try:
        with stop_on_signal(drive):  # a stop signal stops the robot at once
            v, w = drive.limit(args.v, args.w)
            if (v, w) != (args.v, args.w):
                print(f"limited to v {v:+.4f} m/s, w {w:+.4f} rad/s (wheel limit)")
            drive.apply(v, w, args.seconds)
            left, right = robot.to_steps(v, w)
            print(
                f"driving: v {v:+.4f} m/s, w {w:+.4f} rad/s = wheels {left:+.0f}, "
                f"{right:+.0f} steps/s"
            )
            if link is not None:
                reported, sent = link.get_speed(), getattr(drive, "sent", None)
                if sent is not None and reported != tuple(sent):
                    raise RobotError(
                        f"the robot at {link.where} reports wheel speeds {reported} after being "
                        f"sent {tuple(sent)}: wrong protocol or baud rate, or not an e-puck?"
                    )
                print(f"the robot reports wheel speeds {reported}")
            time.sleep(args.seconds)
    finally:
        state = stop_robot(drive)
        if link is not None:
            link.close()
    if state == "not confirmed" or state.startswith("failed"):
        where = f" at {link.where}" if link is not None else ""
        raise RobotError(
            f"the robot{where} did not confirm the stop ({state}): make sure it stands still"
        )
    print(f"stopped ({state})")
    return 0
