"""The sections of the run configuration (each a validated table of the TOML file)."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from hbvs.config.room import RoomConfig
from hbvs.control.endgame import Resolution
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose
from hbvs.core.params import Params
from hbvs.robot.diffdrive import DiffDrive

#: Most steps a run may take (``duration_s * rate_hz``): 28 hours at 10 Hz.
MAX_STEPS = 1_000_000
#: Most pixels of a generated wall texture (``wall_width_m * wall_height_m * texture_px_per_m**2``).
MAX_TEXTURE_PX = 50_000_000
#: Latest time of a scheduled fault, seconds (a run lasts at most 36000 s).
MAX_TIME_S = 1e9
#: Longest file path accepted in the configuration, characters.
MAX_PATH_CHARS = 4096

#: A lens distortion coefficient (OpenCV's k1, k2, p1, p2, k3 stay well inside this).
Coefficient = Annotated[float, Field(ge=-100, le=100)]
#: A fraction of the image size.
Fraction = Annotated[float, Field(ge=0, le=1)]


class StartConfig(Params):
    """Start pose in the target frame (metres, degrees)."""

    x_m: float = Field(0.12, ge=-10, le=10, description="lateral position, right positive")
    z_m: float = Field(-0.40, ge=-10, le=10, description="position along the target's axis")
    phi_deg: float = Field(20.0, ge=-180, le=180, description="heading, left turn positive")

    def pose(self) -> Pose:
        """The start as a :class:`~hbvs.core.geometry.Pose` (radians)."""
        return Pose.from_degrees(self.x_m, self.z_m, self.phi_deg)


class SceneConfig(Params):
    """The wall the target image shows, its texture and an optional checkerboard rig on it."""

    wall_distance_m: float = Field(0.5, gt=0, le=100, description="distance ahead of the target")
    wall_tilt_deg: float = Field(0.0, gt=-80, lt=80, description="turn about the vertical axis")
    wall_width_m: float = Field(
        1.2, gt=0, le=20, description="extent along the wall (plots, rendering)"
    )
    wall_height_m: float = Field(0.8, gt=0, le=20, description="vertical extent (rendering)")
    texture: str = Field(
        "newspaper",
        min_length=1,
        max_length=MAX_PATH_CHARS,
        description="'newspaper' (generated from texture_seed) or an image file",
    )
    texture_seed: int = Field(
        0, ge=0, le=2**32 - 1, description="seed of the generated newspaper page"
    )
    texture_px_per_m: float = Field(1500.0, gt=50, le=10000, description="generated texture scale")
    rig: bool = Field(False, description="paint the checkerboard of [vision.rig] on the wall")
    rig_x_m: float = Field(0.0, ge=-10, le=10, description="rig centre right of the wall centre")
    rig_y_m: float = Field(
        -0.05, ge=-10, le=10, description="rig centre below the wall centre (negative: above)"
    )
    background: int = Field(90, ge=0, le=255, description="grey level beyond the wall")
    room: RoomConfig = RoomConfig()
    target_image: str = Field(
        "",
        max_length=MAX_PATH_CHARS,
        description="load the target image from this file instead of rendering it",
    )

    @model_validator(mode="after")
    def _texture_size(self) -> SceneConfig:
        if self.texture == "newspaper":
            px = self.wall_width_m * self.wall_height_m * self.texture_px_per_m**2
            if px > MAX_TEXTURE_PX:
                raise ValueError(
                    f"the generated texture would have {px:.3g} pixels, more than "
                    f"{MAX_TEXTURE_PX:.0e}: lower texture_px_per_m or the wall's size"
                )
        return self


class CameraConfig(Params):
    """An ideal simulated camera (square pixels, centred principal point)."""

    width: int = Field(640, ge=16, le=4096, description="image width, pixels")
    height: int = Field(480, ge=16, le=4096, description="image height, pixels")
    hfov_deg: float = Field(60.0, gt=1, lt=170, description="horizontal field of view")

    def camera(self) -> Camera:
        """The camera model."""
        return Camera.from_fov(self.width, self.height, self.hfov_deg)


class SensorConfig(Params):
    """What the simulated camera does to the image (image fidelity)."""

    noise_std: float = Field(2.0, ge=0, le=100, description="Gaussian noise, grey levels")
    blur_sigma: float = Field(0.0, ge=0, le=20, description="Gaussian blur, pixels")
    gain: float = Field(1.0, gt=0, le=100, description="exposure factor")
    offset: float = Field(0.0, ge=-255, le=255, description="exposure offset, grey levels")
    gamma: float = Field(
        1.0, gt=0, le=10, description="tone curve out = 255 (in / 255)^gamma after the exposure"
    )
    distortion: tuple[Coefficient, Coefficient, Coefficient, Coefficient, Coefficient] = Field(
        (0.0, 0.0, 0.0, 0.0, 0.0),
        description="lens distortion k1, k2, p1, p2, k3, each in [-100, 100]",
    )


class PointsConfig(Params):
    """The points fidelity: projected wall points instead of images."""

    count: int = Field(1000, ge=4, le=100_000, description="wall points spread over the wall")
    noise_px: float = Field(0.5, ge=0, le=50, description="pixel noise on each projection")
    outlier_fraction: float = Field(0.1, ge=0, lt=1, description="share of wrong matches")


class RobotConfig(Params):
    """Differential-drive geometry and wheel limit (defaults: e-puck)."""

    wheel_radius_m: float = Field(0.0205, gt=0, le=1, description="wheel radius")
    axle_m: float = Field(0.053, gt=0, le=5, description="distance between the wheels")
    steps_per_rev: int = Field(
        1000, gt=0, le=1_000_000, description="motor steps per wheel revolution"
    )
    max_steps_per_s: float = Field(
        1000.0, gt=0, le=100_000, description="wheel speed limit (e-puck2: 1100)"
    )
    whole_steps: bool = Field(
        False, description="simulate stepper wheels: whole steps/s commanded, whole steps moved"
    )

    def drive(self) -> DiffDrive:
        """The differential-drive model."""
        return DiffDrive(self.wheel_radius_m, self.axle_m, self.steps_per_rev, self.max_steps_per_s)

    def resolution(self) -> Resolution:
        """The smallest pose change the wheels can make (they move in whole motor steps)."""
        drive = self.drive()
        return Resolution.of_wheels(drive.metres_per_step, drive.axle_m)


class LoopConfig(Params):
    """Sample rate, delay and time limits of the loop."""

    rate_hz: float = Field(10.0, gt=0, le=1000, description="loop rate (the report: 1 Hz)")
    delay_samples: int = Field(1, ge=0, le=100, description="samples before a command acts")
    duration_s: float = Field(60.0, gt=0, le=36000, description="time limit of the run")
    lost_timeout_s: float = Field(
        2.0,
        gt=0,
        le=3600,
        description="end with 'target lost' after this long without a measurement",
    )
    min_rate_hz: float = Field(
        0.5,
        ge=0,
        le=100,
        description="a real run slower than this stops the robot and ends 'too slow' (0: never)",
    )

    @model_validator(mode="after")
    def _bounded_steps(self) -> LoopConfig:
        steps = self.duration_s * self.rate_hz
        if steps > MAX_STEPS:
            raise ValueError(
                f"duration_s x rate_hz is {steps:.3g} steps, more than {MAX_STEPS:,}: "
                "shorten the run or lower the rate"
            )
        return self


class NoiseConfig(Params):
    """Measurement noise in the model fidelity (standard deviations in pixels)."""

    homography_px: float = Field(
        0.0, ge=0, le=100, description="noise on the image corners H is refitted to"
    )
    epipole_px: float = Field(0.0, ge=0, le=1000, description="noise added to e_CX and e_TX")


class SuccessConfig(Params):
    """When a simulated run counts as having reached the target."""

    position_m: float = Field(
        0.01, gt=0, le=10, description="largest final distance from the target"
    )
    heading_deg: float = Field(0.5, gt=0, le=180, description="largest final heading error")


class FaultParams(Params):
    """Which faults happen, and when (times in seconds of simulated time)."""

    drop_probability: float = Field(0.0, ge=0, le=1, description="chance that a frame is lost")
    occluder: tuple[Fraction, Fraction, Fraction, Fraction] | None = Field(
        None, description="(x, y, w, h) of the image covered, as fractions of its size"
    )
    occluder_from_s: float = Field(0.0, ge=0, le=MAX_TIME_S)
    occluder_until_s: float = Field(1e9, ge=0, le=MAX_TIME_S)
    exposure_jump_at_s: float | None = Field(
        None, ge=0, le=MAX_TIME_S, description="when the exposure jumps"
    )
    exposure_gain: float = Field(1.8, gt=0, le=100, description="brightness factor after the jump")
    outlier_burst_from_s: float | None = Field(None, ge=0, le=MAX_TIME_S)
    outlier_burst_until_s: float = Field(0.0, ge=0, le=MAX_TIME_S)
    outlier_burst_fraction: float = Field(
        0.5, ge=0, lt=1, description="share of the matches that are wrong during a burst"
    )
    kidnap_at_s: float | None = Field(
        None, ge=0, le=MAX_TIME_S, description="when the robot is picked up and put down (once)"
    )
    kidnap_move_m: tuple[float, float] = Field(
        (0.2, 0.0), description="(dx, dz) the robot is carried, target frame, metres"
    )
    kidnap_turn_deg: float = Field(60.0, ge=-360, le=360, description="turn while carried")
    kidnap_frame: Literal["target", "robot"] = Field(
        "target", description="kidnap_move_m in the target's frame, or the robot's (x right)"
    )
    wheel_scale_error: float = Field(
        0.0, ge=-0.5, le=0.5, description="the robot moves this share more than its odometry says"
    )
    heading_drift_deg_m: float = Field(
        0.0,
        ge=-360,
        le=360,
        description="the robot turns this much more than its odometry says, deg per metre its "
        "wheels roll (the mean of both)",
    )

    @model_validator(mode="after")
    def _check(self) -> FaultParams:
        if max(abs(v) for v in self.kidnap_move_m) > 10:
            raise ValueError("kidnap_move_m must stay within 10 m")
        if self.occluder is not None:
            x, y, w, h = self.occluder
            if not (0 <= x < 1 and 0 <= y < 1 and 0 < w <= 1 and 0 < h <= 1):
                raise ValueError("occluder must be (x, y, w, h) fractions within the image")
        return self

    def occluder_px(self, t: float, width: int, height: int) -> tuple[int, int, int, int] | None:
        """The occluded rectangle ``(x0, y0, x1, y1)`` in pixels at time ``t``, or ``None``."""
        if self.occluder is None or not self.occluder_from_s <= t < self.occluder_until_s:
            return None
        x, y, w, h = self.occluder
        return (
            int(x * width),
            int(y * height),
            int(min(1, x + w) * width),
            int(min(1, y + h) * height),
        )

    def gain(self, t: float) -> float:
        """Exposure factor at time ``t``."""
        if self.exposure_jump_at_s is not None and t >= self.exposure_jump_at_s:
            return self.exposure_gain
        return 1.0

    def burst(self, t: float) -> bool:
        """Whether an outlier burst is on at time ``t``."""
        start = self.outlier_burst_from_s
        return start is not None and start <= t < self.outlier_burst_until_s

    def dropped(self, rng: np.random.Generator) -> bool:
        """Draw whether this frame is lost."""
        return self.drop_probability > 0 and bool(rng.random() < self.drop_probability)
