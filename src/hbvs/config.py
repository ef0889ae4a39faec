"""One validated configuration for a run: TOML file, then command-line flags, then checks.

Every value has a default; a TOML file overrides any subset (unknown keys are errors), and the
command line overrides the file. The resolved configuration is saved with every run
(``config.toml``), so a run can be repeated with ``--config RUN/config.toml``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from hbvs.camera import Camera
from hbvs.control.fov_homing import FovHomingParams
from hbvs.control.seed import SeedParams
from hbvs.errors import ConfigError
from hbvs.geometry import Pose
from hbvs.loop import LoopTiming
from hbvs.robot.diffdrive import DiffDrive
from hbvs.sim.faults import FaultParams
from hbvs.sim.render import SensorEffects
from hbvs.sim.world import Wall
from hbvs.vision.params import EstimatorParams


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class StartConfig(_Section):
    """Start pose in the target frame (metres, degrees)."""

    x_m: float = Field(0.12, ge=-10, le=10, description="lateral position, right positive")
    z_m: float = Field(-0.40, ge=-10, le=10, description="position along the target's axis")
    phi_deg: float = Field(20.0, ge=-180, le=180, description="heading, left turn positive")

    def pose(self) -> Pose:
        """The start as a :class:`~hbvs.geometry.Pose` (radians)."""
        return Pose.from_degrees(self.x_m, self.z_m, self.phi_deg)


class SceneConfig(_Section):
    """The wall the target image shows, its texture and an optional checkerboard rig on it."""

    wall_distance_m: float = Field(0.5, gt=0, le=100, description="distance ahead of the target")
    wall_tilt_deg: float = Field(0.0, gt=-80, lt=80, description="turn about the vertical axis")
    wall_width_m: float = Field(1.2, gt=0, description="extent along the wall (plots, rendering)")
    wall_height_m: float = Field(0.8, gt=0, description="vertical extent (rendering)")
    texture: str = Field(
        "newspaper", description="'newspaper' (generated from texture_seed) or an image file"
    )
    texture_seed: int = Field(0, ge=0, description="seed of the generated newspaper page")
    texture_px_per_m: float = Field(1500.0, gt=50, le=10000, description="generated texture scale")
    rig: bool = Field(False, description="paint the checkerboard of [vision.rig] on the wall")
    rig_x_m: float = Field(0.0, description="rig centre right of the wall centre")
    rig_y_m: float = Field(-0.05, description="rig centre below the wall centre (negative: above)")
    background: int = Field(90, ge=0, le=255, description="grey level beyond the wall")
    target_image: str = Field(
        "", description="load the target image from this file instead of rendering it"
    )

    def wall(self) -> Wall:
        """The wall of the simulated world."""
        return Wall(
            self.wall_distance_m,
            math.radians(self.wall_tilt_deg),
            self.wall_width_m,
            self.wall_height_m,
        )


class CameraConfig(_Section):
    """An ideal simulated camera (square pixels, centred principal point)."""

    width: int = Field(640, ge=16, le=8192, description="image width, pixels")
    height: int = Field(480, ge=16, le=8192, description="image height, pixels")
    hfov_deg: float = Field(60.0, gt=1, lt=170, description="horizontal field of view")

    def camera(self) -> Camera:
        """The camera model."""
        return Camera.from_fov(self.width, self.height, self.hfov_deg)


class SensorConfig(_Section):
    """What the simulated camera does to the image (image fidelity)."""

    noise_std: float = Field(2.0, ge=0, le=100, description="Gaussian noise, grey levels")
    blur_sigma: float = Field(0.0, ge=0, le=20, description="Gaussian blur, pixels")
    gain: float = Field(1.0, gt=0, description="exposure factor")
    offset: float = Field(0.0, description="exposure offset, grey levels")
    distortion: tuple[float, float, float, float, float] = Field(
        (0.0, 0.0, 0.0, 0.0, 0.0), description="lens distortion k1, k2, p1, p2, k3"
    )

    def effects(self) -> SensorEffects:
        """The renderer's sensor effects."""
        return SensorEffects(self.noise_std, self.blur_sigma, self.gain, self.offset)


class PointsConfig(_Section):
    """The points fidelity: projected wall points instead of images."""

    count: int = Field(1000, ge=4, le=100_000, description="wall points spread over the wall")
    noise_px: float = Field(0.5, ge=0, le=50, description="pixel noise on each projection")
    outlier_fraction: float = Field(0.1, ge=0, lt=1, description="share of wrong matches")


class RobotConfig(_Section):
    """Differential-drive geometry and wheel limit (defaults: e-puck)."""

    wheel_radius_m: float = Field(0.0205, gt=0, description="wheel radius")
    axle_m: float = Field(0.053, gt=0, description="distance between the wheels")
    steps_per_rev: int = Field(1000, gt=0, description="motor steps per wheel revolution")
    max_steps_per_s: float = Field(1000.0, gt=0, description="wheel speed limit (e-puck2: 1100)")

    def drive(self) -> DiffDrive:
        """The differential-drive model."""
        return DiffDrive(self.wheel_radius_m, self.axle_m, self.steps_per_rev, self.max_steps_per_s)


class LoopConfig(_Section):
    """Sample rate, delay and time limits of the loop."""

    rate_hz: float = Field(10.0, gt=0, le=1000, description="loop rate (the report: 1 Hz)")
    delay_samples: int = Field(1, ge=0, le=100, description="samples before a command acts")
    duration_s: float = Field(60.0, gt=0, le=36000, description="time limit of the run")
    lost_timeout_s: float = Field(
        2.0, gt=0, description="end with 'target lost' after this long without a measurement"
    )

    def timing(self) -> LoopTiming:
        """The loop's timing."""
        return LoopTiming(
            1.0 / self.rate_hz, self.delay_samples, self.duration_s, self.lost_timeout_s
        )


class NoiseConfig(_Section):
    """Measurement noise in the model fidelity (standard deviations in pixels)."""

    homography_px: float = Field(
        0.0, ge=0, le=100, description="noise on the image corners H is refitted to"
    )
    epipole_px: float = Field(0.0, ge=0, le=1000, description="noise added to e_CX and e_TX")


class ControllerConfig(_Section):
    """Which controller, and its parameters."""

    name: Literal["fov_homing", "seed", "improved"] = Field(
        "fov_homing", description="fov_homing (recommended; alias improved) or the report's seed"
    )
    seed: SeedParams = SeedParams()
    fov_homing: FovHomingParams = FovHomingParams()

    @property
    def resolved(self) -> str:
        """The controller's own name, aliases resolved."""
        return "fov_homing" if self.name == "improved" else self.name


class SuccessConfig(_Section):
    """When a simulated run counts as having reached the target."""

    position_m: float = Field(0.01, gt=0, description="largest final distance from the target")
    heading_deg: float = Field(0.5, gt=0, description="largest final heading error")


class SimConfig(_Section):
    """Everything ``hbvs simulate`` needs."""

    fidelity: Literal["model", "points", "image"] = Field(
        "image", description="closed form, projected points, or rendered images + vision"
    )
    random_seed: int = Field(0, ge=0, description="seed of every random draw of the run")
    start: StartConfig = StartConfig()
    scene: SceneConfig = SceneConfig()
    camera: CameraConfig = CameraConfig()
    sensor: SensorConfig = SensorConfig()
    points: PointsConfig = PointsConfig()
    vision: EstimatorParams = EstimatorParams()
    faults: FaultParams = FaultParams()
    robot: RobotConfig = RobotConfig()
    loop: LoopConfig = LoopConfig()
    noise: NoiseConfig = NoiseConfig()
    controller: ControllerConfig = ControllerConfig()
    success: SuccessConfig = SuccessConfig()


def format_validation_error(exc: ValidationError) -> str:
    """One line naming each offending key, what is wrong with it, and the value given."""
    parts = []
    for err in exc.errors():
        where = ".".join(str(p) for p in err["loc"]) or "config"
        msg = err["msg"].removeprefix("Value error, ")
        given = err.get("input")
        shown = "" if isinstance(given, dict) or err["type"] == "missing" else f" (got {given!r})"
        parts.append(f"{where}: {msg}{shown}")
    return "invalid configuration: " + "; ".join(parts)


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` laid over it, recursively for nested tables."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning every failure into a one-line :class:`ConfigError`."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(f"config path is a folder, not a file: {path}") from None
    except PermissionError:
        raise ConfigError(f"config file is not readable (permission denied): {path}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file is not UTF-8 text: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {exc}") from None


def resolve_config(path: Path | None = None, overrides: dict[str, Any] | None = None) -> SimConfig:
    """Defaults, then the TOML file at ``path``, then ``overrides``; validated.

    Raises
    ------
    ConfigError
        The file is missing or malformed, or a value is unknown or out of range.
    """
    data: dict[str, Any] = read_toml(path) if path is not None else {}
    data = deep_merge(data, overrides or {})
    try:
        return SimConfig.model_validate(data)
    except ValidationError as exc:
        source = f" in {path}" if path is not None else ""
        raise ConfigError(format_validation_error(exc) + source) from None


def dump_config(config: BaseModel) -> str:
    """The configuration as TOML text (every value, defaults included)."""
    return tomli_w.dumps(config.model_dump(mode="json", exclude_none=True))


_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def _reference_rows(model: type[BaseModel], prefix: str, out: list[str]) -> None:
    rows, subtables = [], []
    for name, f in model.model_fields.items():
        ann = f.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            subtables.append((f"{prefix}.{name}" if prefix else name, ann))
            continue
        bounds = [
            f"{sym} {getattr(m, key)}"
            for m in f.metadata
            for key, sym in _BOUNDS
            if getattr(m, key, None) is not None
        ]
        kind = str(ann).replace("typing.", "") if not isinstance(ann, type) else ann.__name__
        default = f.get_default(call_default_factory=True)
        cells = [f"`{name}`", f"`{default!r}`", kind, ", ".join(bounds), f.description or ""]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    if rows:
        doc = (model.__doc__ or "").strip().splitlines()[0]
        out += [f"## `[{prefix}]`" if prefix else "## Top level", "", doc, ""]
        out += ["| key | default | type | range | meaning |", "|---|---|---|---|---|", *rows, ""]
    for sub_prefix, sub in subtables:
        _reference_rows(sub, sub_prefix, out)


def config_reference(model: type[BaseModel] = SimConfig) -> str:
    """Markdown reference of every configuration key (``docs/configuration.md`` is this)."""
    out = [
        "# Configuration",
        "",
        "`hbvs simulate --config FILE` reads a TOML file holding any part of this; flags override",
        "it; every run saves the whole resolved configuration as `config.toml` in its folder.",
        "`hbvs config` prints the defaults as TOML, a starting point for your own file. Unknown",
        "keys and values out of range are errors that name the key. Units are in the names",
        "(`_m`, `_s`, `_deg`, `_px`, `_hz`). This page is generated by",
        "`hbvs.config.config_reference()`; a test keeps it in step with the code.",
        "",
    ]
    _reference_rows(model, "", out)
    return "\n".join(out)
