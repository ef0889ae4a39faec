"""Differential-drive geometry: (v, w) to wheel speeds and back, and the wheel-speed limit."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hbvs.core.errors import ConfigError
from hbvs.core.geometry import wrap_angle


@dataclass(frozen=True)
class DiffDrive:
    """Geometry and limits of a two-wheeled differential-drive robot.

    The defaults are the e-puck's: wheels of 20.5 mm radius 53 mm apart, stepper motors with
    1000 steps per wheel revolution and at most 1000 steps/s (about 0.129 m/s at the wheel).

    Attributes
    ----------
    wheel_radius_m : float
        Wheel radius, metres.
    axle_m : float
        Distance between the wheel contact points, metres.
    steps_per_rev : int
        Motor steps per wheel revolution.
    max_steps_per_s : float
        Largest wheel speed the motors accept, steps/s (either sign).
    """

    wheel_radius_m: float = 0.0205
    axle_m: float = 0.053
    steps_per_rev: int = 1000
    max_steps_per_s: float = 1000.0

    def __post_init__(self) -> None:
        for name in ("wheel_radius_m", "axle_m", "steps_per_rev", "max_steps_per_s"):
            value = getattr(self, name)
            try:
                ok = value > 0 and math.isfinite(value)
            except TypeError:
                ok = False
            if not ok:
                raise ConfigError(f"robot {name} must be a positive finite number, got {value!r}")
        if not math.isfinite(self.max_wheel_speed) or self.max_wheel_speed <= 0:
            raise ConfigError(
                f"the robot's wheel limit ({self.max_wheel_speed!r} m/s) is not a positive finite "
                "number: check wheel_radius_m, steps_per_rev and max_steps_per_s"
            )

    @classmethod
    def epuck1(cls) -> DiffDrive:
        """The e-puck (version 1): 1000 steps/s at most."""
        return cls()

    @classmethod
    def epuck2(cls) -> DiffDrive:
        """The e-puck2: same mechanics; its firmware accepts up to 1100 steps/s."""
        return cls(max_steps_per_s=1100.0)

    @property
    def metres_per_step(self) -> float:
        """Wheel travel per motor step, metres."""
        return 2.0 * math.pi * self.wheel_radius_m / self.steps_per_rev

    @property
    def max_wheel_speed(self) -> float:
        """Largest wheel rim speed, m/s."""
        return self.max_steps_per_s * self.metres_per_step

    def wheel_speeds(self, v: float, w: float) -> tuple[float, float]:
        """Left and right wheel rim speeds (m/s) for body velocities ``v`` (m/s), ``w`` (rad/s)."""
        half = 0.5 * self.axle_m * w
        return v - half, v + half

    def body_velocity(self, left: float, right: float) -> tuple[float, float]:
        """``(v, w)`` (m/s, rad/s) from left and right wheel rim speeds (m/s)."""
        return 0.5 * (left + right), (right - left) / self.axle_m

    def to_steps(self, v: float, w: float) -> tuple[float, float]:
        """Left and right wheel speeds in steps/s for ``(v, w)``, not limited."""
        left, right = self.wheel_speeds(v, w)
        return left / self.metres_per_step, right / self.metres_per_step

    def from_steps(self, left_steps: float, right_steps: float) -> tuple[float, float]:
        """``(v, w)`` from wheel speeds in steps/s."""
        return self.body_velocity(
            left_steps * self.metres_per_step, right_steps * self.metres_per_step
        )

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """Scale ``(v, w)`` down so that neither wheel exceeds its limit, keeping the curvature.

        Both wheels are scaled by the same factor, so ``w / v`` (the path's curvature) and the
        direction of motion are kept; a command within the limits is returned unchanged. Safe
        for any input: anything that is not a pair of finite numbers (NaN, infinity, a string)
        gives ``(0, 0)``; a huge finite command is scaled like any other. The result is always
        finite and within the limit.
        """
        try:
            v, w = float(v), float(w)
        except (TypeError, ValueError):
            return 0.0, 0.0
        if not (math.isfinite(v) and math.isfinite(w)):
            return 0.0, 0.0
        scale = max(abs(v), abs(w), 1.0)  # so that a huge command cannot overflow
        v0, w0 = v / scale, w / scale
        left, right = self.wheel_speeds(v0, w0)
        ratio = max(abs(left), abs(right)) / self.max_wheel_speed  # of (v0, w0)
        if ratio * scale <= 1.0:
            return v, w
        v, w = v0 / ratio, w0 / ratio
        left, right = self.wheel_speeds(v, w)
        over = max(abs(left), abs(right)) / self.max_wheel_speed
        if over > 1.0:  # rounding put a wheel a hair over its limit
            v, w = v / over, w / over
        return v, w


def quickest_homing_s(x_m: float, z_m: float, phi_rad: float, drive: DiffDrive) -> float:
    """Time of the quickest rotate-straight-rotate path from a pose to the target, seconds.

    The robot turns in place toward the target, drives straight to it and turns back to zero
    heading, each at the wheel limit (``drive.max_wheel_speed`` on the straight, both wheels
    at it in opposite directions on the turns: ``2 v_wheel / axle``), forward or backward,
    whichever is quicker. Accelerations are not modelled (the wheels' speed is set at once),
    so this is the physical limit of a kinematic unicycle for this kind of path.

    Parameters
    ----------
    x_m, z_m : float
        Start position in the target frame (``x`` right, ``z`` along the target's optical
        axis), metres.
    phi_rad : float
        Start heading, radians, left turn positive (moving forward changes the position by
        ``(-sin phi, cos phi)`` per metre).
    drive : DiffDrive
        The robot's wheels and their limit.

    Returns
    -------
    float
        Seconds: distance / wheel speed plus total turning / turn rate at the limit.
    """
    v = drive.max_wheel_speed
    w = 2.0 * v / drive.axle_m
    distance = math.hypot(x_m, z_m)
    if distance == 0.0:
        return abs(wrap_angle(phi_rad)) / w
    towards = math.atan2(x_m, -z_m)  # the heading that drives forward onto the target
    best = math.inf
    for heading in (towards, wrap_angle(towards + math.pi)):  # forward, or backward
        turning = abs(wrap_angle(heading - phi_rad)) + abs(wrap_angle(heading))
        best = min(best, distance / v + turning / w)
    return best
