"""The controller a configuration names: its settings and the factory."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from hbvs.control.base import Controller
from hbvs.control.endgame import Resolution
from hbvs.control.fov_homing import FovHomingController, FovHomingParams
from hbvs.control.search import SearchParams, with_search
from hbvs.control.seed import SeedController, SeedParams
from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError
from hbvs.core.params import Params


class ControllerConfig(Params):
    """Which controller, and its parameters."""

    name: Literal["fov_homing", "seed", "improved"] = Field(
        "fov_homing", description="fov_homing (recommended; alias improved) or the report's seed"
    )
    seed: SeedParams = SeedParams()
    fov_homing: FovHomingParams = FovHomingParams()
    search: SearchParams = SearchParams()

    @property
    def resolved(self) -> str:
        """The controller's own name, aliases resolved."""
        return "fov_homing" if self.name == "improved" else self.name

    @property
    def wall_distance_estimate_m(self) -> float:
        """``d_hat`` of the controller in use: it scales pose estimates into metres."""
        params = self.seed if self.resolved == "seed" else self.fov_homing
        return params.wall_distance_estimate_m


def make_controller(
    config: ControllerConfig, camera: Camera, resolution: Resolution | None = None
) -> Controller:
    """The controller ``config.name`` names, for this camera and the wheels' resolution."""
    name = config.resolved
    if name == "seed":
        seed = SeedController(config.seed, camera.alpha_x)
        return with_search(seed, config.search, True, camera.hfov)
    if name == "fov_homing":
        inner = FovHomingController(config.fov_homing, camera.hfov, resolution)
        return with_search(inner, config.search, False, camera.hfov)
    raise ConfigError(f"unknown controller {name!r}")
