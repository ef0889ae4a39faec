"""The controller a configuration names: its settings and the factory."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from hbvs.control.base import Controller, WheelLimit
from hbvs.control.endgame import Resolution
from hbvs.control.fov_homing import FovHomingController, FovHomingParams
from hbvs.control.nmpc import NmpcController, NmpcParams
from hbvs.control.polar import PolarController, PolarParams
from hbvs.control.search import SearchParams, with_search
from hbvs.control.seed import SeedController, SeedParams
from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError
from hbvs.core.params import Params


class ControllerConfig(Params):
    """Which controller, and its parameters."""

    name: Literal["fov_homing", "seed", "improved", "polar", "nmpc"] = Field(
        "fov_homing",
        description="fov_homing (recommended; alias improved), the report's seed, the classic "
        "polar law of Aicardi et al. (1995), or nmpc (needs the nmpc extra: CasADi)",
    )
    seed: SeedParams = SeedParams()
    fov_homing: FovHomingParams = FovHomingParams()
    polar: PolarParams = PolarParams()
    nmpc: NmpcParams = NmpcParams()
    search: SearchParams = SearchParams()

    @property
    def resolved(self) -> str:
        """The controller's own name, aliases resolved."""
        return "fov_homing" if self.name == "improved" else self.name

    @property
    def wall_distance_estimate_m(self) -> float:
        """``d_hat`` of the controller in use: it scales pose estimates into metres."""
        params = {"seed": self.seed, "polar": self.polar, "nmpc": self.nmpc}
        return params.get(self.resolved, self.fov_homing).wall_distance_estimate_m


def make_controller(
    config: ControllerConfig,
    camera: Camera,
    resolution: Resolution | None = None,
    limit: WheelLimit | None = None,
) -> Controller:
    """The controller ``config.name`` names, for this camera, the wheels' resolution and, where
    known, the wheels' limit (which the homing controller's own commands then keep).
    """
    name = config.resolved
    if name == "seed":
        seed = SeedController(config.seed, camera.alpha_x)
        return with_search(seed, config.search, True, camera.hfov)
    if name == "fov_homing":
        inner = FovHomingController(config.fov_homing, camera.hfov, resolution, limit)
        return with_search(inner, config.search, False, camera.hfov)
    if name == "polar":
        return with_search(PolarController(config.polar, limit), config.search, False, camera.hfov)
    if name == "nmpc":
        nmpc = NmpcController(config.nmpc, camera.hfov, limit)
        return with_search(nmpc, config.search, False, camera.hfov)
    raise ConfigError(f"unknown controller {name!r}")
