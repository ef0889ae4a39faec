"""Faults for robustness studies.

Of the camera: dropped frames, an occluder, an exposure jump, bursts of outlier matches. Of the
world: a kidnap, the robot carried away once. Each is off by default and acts only inside its
time window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hbvs.config.sections import FaultParams
from hbvs.core.geometry import Pose, wrap_angle


@dataclass
class Kidnap:
    """The robot carried away once, at the first step at or after ``at_s`` (a world event: the
    simulator's drive applies it before it moves the robot on).

    Attributes
    ----------
    at_s : float
        When, seconds of simulated time.
    move_m : tuple of float
        ``(dx, dz)`` added to the position in the target frame, metres.
    turn_deg : float
        Added to the heading, degrees.
    """

    at_s: float
    move_m: tuple[float, float]
    turn_deg: float
    robot_frame: bool = False
    """``move_m`` in the robot's frame (x to its right, z ahead), not the target's."""
    done: bool = False

    @classmethod
    def from_faults(cls, faults: FaultParams) -> Kidnap | None:
        """The kidnap of a ``[faults]`` table, if it has one."""
        if faults.kidnap_at_s is None:
            return None
        dx, dz = faults.kidnap_move_m
        robot = faults.kidnap_frame == "robot"
        return cls(faults.kidnap_at_s, (dx, dz), faults.kidnap_turn_deg, robot)

    def __call__(self, pose: Pose, t: float) -> Pose:
        """The pose after the event at time ``t`` (s): moved once, then as it is."""
        if self.done or t < self.at_s:
            return pose
        self.done = True
        dx, dz = self.move_m
        if self.robot_frame:  # the robot's axes in the target frame: right (c, s), ahead (-s, c)
            c, s = math.cos(pose.phi), math.sin(pose.phi)
            dx, dz = c * dx - s * dz, s * dx + c * dz
        phi = float(wrap_angle(pose.phi + math.radians(self.turn_deg)))
        return Pose(pose.x + dx, pose.z + dz, phi)


def slip(faults: FaultParams) -> tuple[float, float]:
    """The ``(scale, drift rad/m)`` by which the robot moves unlike its odometry
    (:class:`~hbvs.sim.world.SimDrive`).
    """
    return faults.wheel_scale_error, math.radians(faults.heading_drift_deg_m)


def scramble_tiles(
    image: np.ndarray, fraction: float, rng: np.random.Generator, tile: int = 32
) -> np.ndarray:
    """Swap a ``fraction`` of the image's tiles among themselves.

    The swapped tiles hold features that match the target at the wrong places: an outlier
    burst, as a repeated pattern or a reflection would make.
    """
    h, w = image.shape[:2]
    ny, nx = h // tile, w // tile
    n = ny * nx
    k = int(round(fraction * n))
    if k < 2:
        return image
    out = image.copy()
    chosen = rng.choice(n, size=k, replace=False)
    shuffled = rng.permutation(chosen)
    for a, b in zip(chosen, shuffled, strict=True):
        ay, ax = divmod(int(a), nx)
        by, bx = divmod(int(b), nx)
        out[ay * tile : (ay + 1) * tile, ax * tile : (ax + 1) * tile] = image[
            by * tile : (by + 1) * tile, bx * tile : (bx + 1) * tile
        ]
    return out
