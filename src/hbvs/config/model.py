"""One validated configuration for a run: TOML file, then command-line flags, then checks.

Every value has a default; a TOML file overrides any subset (unknown keys are errors), and the
command line overrides the file. The resolved configuration is saved with every run
(``config.toml``), so a run can be repeated with ``--config RUN/config.toml``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, ValidationError

from hbvs.config.route import RouteConfig
from hbvs.config.sections import (
    CameraConfig,
    FaultParams,
    LoopConfig,
    NoiseConfig,
    PointsConfig,
    RobotConfig,
    SceneConfig,
    SensorConfig,
    StartConfig,
    SuccessConfig,
)
from hbvs.config.world import WorldConfig
from hbvs.control.factory import ControllerConfig
from hbvs.core.errors import ConfigError
from hbvs.core.params import Params, describe_validation_error
from hbvs.core.tomlio import deep_merge, dump_toml, read_toml
from hbvs.vision.params import EstimatorParams


class SimConfig(Params):
    """Everything ``hbvs simulate`` needs."""

    fidelity: Literal["model", "points", "image"] = Field(
        "image", description="closed form, projected points, or rendered images + vision"
    )
    random_seed: int = Field(
        0, ge=0, le=2**63 - 1, description="seed of every random draw of the run"
    )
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
    route: RouteConfig = RouteConfig()
    world: WorldConfig = WorldConfig()


def format_validation_error(exc: ValidationError) -> str:
    """One line naming each offending key, what is wrong with it, and the value given."""
    return "invalid configuration: " + describe_validation_error(exc)


def resolve_config(path: Path | None = None, overrides: dict[str, Any] | None = None) -> SimConfig:
    """Defaults, then the TOML file at ``path``, then ``overrides``; validated.

    The file is validated on its own first, so that a mistake in it is named even where an
    override (a command-line flag) replaces the value: the file would fail without the flag.

    Raises
    ------
    ConfigError
        The file is missing or malformed, or a value (of the file, or of the overrides) is
        unknown or out of range.
    """
    data: dict[str, Any] = read_toml(path) if path is not None else {}
    if path is not None and overrides:  # before merging: an override would hide a bad value
        _validate(data, f" in {path}")
    return _validate(deep_merge(data, overrides or {}), f" in {path}" if path is not None else "")


def _validate(data: dict[str, Any], source: str) -> SimConfig:
    """``data`` as a configuration; a :class:`ConfigError` naming ``source`` if it is not one."""
    try:
        return SimConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc) + source) from None


def dump_config(config: BaseModel) -> str:
    """The configuration as TOML text (every value, defaults included)."""
    return dump_toml(config.model_dump(mode="json", exclude_none=True))
