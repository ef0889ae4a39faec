"""Many simulated runs: start poses over a workspace times noise seeds, for several controllers.

A run counts as a success when the robot ends within the success tolerance of the target, the
target's centre stayed in view at every step, and the run converged within its time limit.
This module plans a sweep (:func:`plan_sweep`); :mod:`hbvs.studies.sweep_run` runs it, on the
local cores (a process pool) or on an existing Dask distributed cluster, and is re-exported
here (:func:`run_sweep`, :func:`execute`, :func:`run_task`), as is what a run is and the row
it leaves (:class:`Task`, ``ROW_FIELDS``, from the leaf :mod:`hbvs.studies.rows`).
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hbvs.config import SimConfig
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose, homography_from_pose, transfer_points
from hbvs.core.tomlio import deep_merge
from hbvs.sim.build import make_wall
from hbvs.studies.rows import ROW_FIELDS, Task
from hbvs.studies.sweep_run import SweepInterrupted, execute, run_sweep, run_task

__all__ = [
    "ROW_FIELDS",
    "SweepInterrupted",
    "Task",
    "Variant",
    "Workspace",
    "central_half_in_view",
    "execute",
    "inside_room",
    "make_tasks",
    "parse_variants",
    "plan_sweep",
    "run_sweep",
    "run_task",
    "sample_starts",
]


@dataclass(frozen=True)
class Workspace:
    """The region start poses are drawn from (metres, degrees).

    The default is the region where the robot starts with the target in view: only starts with
    the central half of the target image in view are kept, and a run succeeds only if the
    target's centre stays in view throughout. :meth:`room` is the whole room, facing anywhere:
    starts need only lie inside the room, and the controller may search.
    """

    x_m: tuple[float, float] = (-0.25, 0.25)
    z_m: tuple[float, float] = (-0.80, -0.20)
    phi_deg: tuple[float, float] = (-30.0, 30.0)
    needs_view: bool = True

    @classmethod
    def room(cls) -> Workspace:
        """The room: x in [-0.5, 0.5] m, z in [-1.0, -0.15] m, any heading."""
        return cls((-0.5, 0.5), (-1.0, -0.15), (-180.0, 180.0), needs_view=False)

    def with_box(
        self,
        x_m: tuple[float, float] | None = None,
        z_m: tuple[float, float] | None = None,
        phi_deg: tuple[float, float] | None = None,
    ) -> Workspace:
        """The same workspace with some of its ranges replaced."""
        return Workspace(x_m or self.x_m, z_m or self.z_m, phi_deg or self.phi_deg, self.needs_view)


#: Closest a start may be to a wall of the room, metres (about an e-puck's radius).
ROOM_CLEARANCE_M = 0.04


def inside_room(config: SimConfig, pose: Pose) -> bool:
    """Whether a start lies inside the room, clear of its walls."""
    room, c = config.scene.room, ROOM_CLEARANCE_M
    return (
        abs(pose.x) <= room.half_width_m - c
        and -room.back_m + c <= pose.z <= config.scene.wall_distance_m - c
    )


#: The controllers a sweep can compare.
CONTROLLER_NAMES = ("fov_homing", "improved", "seed", "polar", "polar_true", "nmpc")


@dataclass(frozen=True)
class Variant:
    """One controller setting to compare: a name and the configuration it changes."""

    name: str
    overrides: dict[str, Any]


def parse_variants(
    names: Sequence[str], epipoles: Sequence[str], true_depth_m: float = 0.5
) -> list[Variant]:
    """Controllers (``seed``, ``fov_homing``, ``improved``, ``polar``, ``polar_true``, ``nmpc``)
    times epipole sources for the seed.

    A name given twice (or an alias beside its controller) is run once. The seed needs
    epipoles, so it is run once per source (named ``seed:SOURCE``; the rig source
    puts the rig on the wall); the homography-only controllers are run once each.
    ``polar_true`` is the polar law with the wall's true distance ``true_depth_m`` as its
    ``d_hat`` (the reference: ``polar`` keeps its configured estimate).
    """
    out: list[Variant] = []
    names = list(dict.fromkeys("fov_homing" if n == "improved" else n for n in names))
    if "nmpc" in names and importlib.util.find_spec("casadi") is None:
        raise ConfigError('the nmpc controller needs CasADi: pip install "hbvs[nmpc]"')
    for name in names:
        if name == "seed":
            for src in epipoles:
                over: dict[str, Any] = {"controller": {"name": "seed"}, "vision": {"epipoles": src}}
                if src == "rig":
                    over["scene"] = {"rig": True}
                out.append(Variant(f"seed:{src}", over))
        elif name in ("fov_homing", "improved"):
            out.append(Variant("fov_homing", {"controller": {"name": "fov_homing"}}))
        elif name in ("polar", "nmpc"):
            out.append(Variant(name, {"controller": {"name": name}}))
        elif name == "polar_true":
            depth = {"wall_distance_estimate_m": true_depth_m}
            out.append(Variant(name, {"controller": {"name": "polar", "polar": depth}}))
        else:
            raise ConfigError(
                f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_NAMES)}"
            )
    return out


def central_half_in_view(config: SimConfig, pose: Pose) -> bool:
    """Whether the central half (in width and height) of the target image is in the view."""
    cam = config.camera.camera()
    wall = make_wall(config.scene)
    H = homography_from_pose(pose, cam.K, wall.distance_m, wall.normal)
    w, h = cam.width - 1, cam.height - 1
    quad = np.array(
        [[w / 4, h / 4], [3 * w / 4, h / 4], [3 * w / 4, 3 * h / 4], [w / 4, 3 * h / 4]]
    )
    hom = np.column_stack([quad, np.ones(4)]) @ H.T
    if np.any(hom[:, 2] <= 0):
        return False
    pix = transfer_points(H, quad)
    return bool(cam.contains(pix).all())


def sample_starts(
    config: SimConfig,
    workspace: Workspace,
    samples: int | None = None,
    grid: tuple[int, int, int] | None = None,
    seed: int = 0,
) -> list[Pose]:
    """Start poses of the workspace: with the target in view, or inside the room (see
    :class:`Workspace`).

    ``samples`` uniform draws (seeded by ``seed``), or an ``NX x NZ x NPHI`` grid (a full turn
    of headings is sampled without repeating its end).
    """
    keep = central_half_in_view if workspace.needs_view else inside_room
    if grid is not None:
        nx, nz, nphi = grid
        xs = np.linspace(*workspace.x_m, nx)
        zs = np.linspace(*workspace.z_m, nz)
        lo, hi = workspace.phi_deg
        ps = np.linspace(lo, hi, nphi, endpoint=hi - lo < 360.0)
        candidates = [Pose.from_degrees(x, z, p) for p in ps for z in zs for x in xs]
        return [c for c in candidates if keep(config, c)]
    if samples is None:
        raise ConfigError("give --samples N or --grid NX,NZ,NPHI")
    rng = np.random.default_rng(seed)
    out: list[Pose] = []
    for _ in range(100 * samples):
        if len(out) == samples:
            break
        c = Pose.from_degrees(
            rng.uniform(*workspace.x_m),
            rng.uniform(*workspace.z_m),
            rng.uniform(*workspace.phi_deg),
        )
        if keep(config, c):
            out.append(c)
    return out


def make_tasks(
    base: dict[str, Any],
    variants: Iterable[Variant],
    starts: Iterable[Pose],
    seeds: int,
    needs_view: bool = True,
) -> list[Task]:
    """Every variant x start x seed, each with its own validated configuration."""
    tasks = []
    starts = list(starts)
    for v in variants:
        cfg = deep_merge(base, v.overrides)
        SimConfig.model_validate(cfg)  # fail early, in the caller, on a bad setting
        for p in starts:
            for k in range(seeds):
                over = {
                    "start": {"x_m": p.x, "z_m": p.z, "phi_deg": math.degrees(p.phi)},
                    "random_seed": k,
                }
                phi = math.degrees(p.phi)
                tasks.append(Task(v.name, deep_merge(cfg, over), p.x, p.z, phi, k, needs_view))
    return tasks


def plan_sweep(
    config: SimConfig,
    controllers: Sequence[str],
    epipoles: Sequence[str],
    *,
    workspace: Workspace | None = None,
    samples: int | None = None,
    grid: tuple[int, int, int] | None = None,
    seeds: int = 1,
    seed: int = 0,
) -> list[Task]:
    """Every run of a sweep: start poses of the workspace x controller variants x noise seeds.

    Raises
    ------
    ConfigError
        Neither ``samples`` nor ``grid``, no start with the target in view, or an unknown
        controller or setting.
    """
    if samples is None and grid is None:
        raise ConfigError("give --samples N (random starts) or --grid NX,NZ,NPHI")
    workspace = workspace or Workspace()
    if not workspace.needs_view and not config.scene.room.enabled:
        raise ConfigError("the room workspace needs the room: set [scene.room] enabled = true")
    starts = sample_starts(config, workspace, samples, grid, seed)
    if not starts:
        where = "has the target in view" if workspace.needs_view else "lies inside the room"
        raise ConfigError(f"no start pose of the workspace {where}")
    variants = parse_variants(controllers, epipoles, config.scene.wall_distance_m)
    base = config.model_dump(mode="json", exclude_none=True)
    return make_tasks(base, variants, starts, seeds, workspace.needs_view)
