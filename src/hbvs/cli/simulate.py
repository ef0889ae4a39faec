"""``hbvs simulate``: one simulated homing run, its log, figures and summary."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hbvs.cli.args import (
    OVERWRITE_HELP,
    default,
    model_number,
    parse_start,
    path_arg,
    rerun_option,
    world_options,
    world_overrides,
)
from hbvs.cli.common import EXIT_NOT_REACHED, recorders
from hbvs.config.model import SimConfig
from hbvs.config.sections import CameraConfig, LoopConfig, NoiseConfig, SceneConfig

if TYPE_CHECKING:
    from hbvs.record.plan import OutputPlan
from hbvs.control.factory import ControllerConfig
from hbvs.control.seed import SeedParams


def add_parser(sub: Any) -> None:
    """Register ``simulate`` and its options."""
    cam = CameraConfig
    sim = sub.add_parser(
        "simulate",
        help="simulate a homing run and write its log, figures and summary",
        description="Simulate a homing run. Defaults: the report's start (0.12 m, -0.40 m, "
        f"20 deg), wall {default(SceneConfig, 'wall_distance_m'):g} m ahead of the target, "
        f"{default(cam, 'width')}x{default(cam, 'height')} camera with a "
        f"{default(cam, 'hfov_deg'):g} deg horizontal field of view, rendered images through "
        f"the real vision front end, the {default(ControllerConfig, 'name')} controller. "
        "Exit status 0: target reached; 3: not reached.",
    )
    sim.add_argument("--config", type=path_arg, help="TOML file with any part of the configuration")
    sim.add_argument(
        "--start", type=parse_start, metavar="X,Z,PHI_DEG", help="start pose (m, m, deg)"
    )
    sim.add_argument(
        "--fidelity",
        choices=["model", "points", "image"],
        help="closed form, projected points + robust fit, or rendered images + vision (default)",
    )
    sim.add_argument(
        "--epipoles",
        choices=["homography", "fundamental", "rig"],
        help="epipole source in points and image fidelity (default: homography)",
    )
    sim.add_argument("--rig", action="store_true", help="put the checkerboard rig on the wall")
    world_options(sim)
    sim.add_argument("--video", type=path_arg, metavar="OUT.mp4", help="write a video of the run")
    sim.add_argument(
        "--record",
        type=path_arg,
        metavar="DIR",
        help="save frames, target and calibration (replay) in a new or empty folder "
        "(image fidelity)",
    )
    sim.add_argument(
        "--bag",
        type=path_arg,
        metavar="DIR",
        help="write the run as a ROS 2 bag (MCAP) in a new or empty folder, never replaced "
        "(needs hbvs[bags]): camera images as rendered (mono8, bgr8; the points and model "
        "fidelities have no images, the rest is written), camera_info, /cmd_vel (Twist), the "
        "estimated and the true pose (PoseStamped, frame target_optical_frame); hbvs replay "
        "reads it",
    )
    rerun_option(sim)
    sim.add_argument(
        "--progress", action="store_true", help="show a progress bar (default: on a terminal)"
    )
    sim.add_argument(
        "--controller",
        choices=["fov_homing", "improved", "seed", "polar", "nmpc"],
        help="fov_homing (alias improved), the report's seed law, the classic polar law, or nmpc "
        f"(needs the nmpc extra) (default {default(ControllerConfig, 'name')})",
    )
    _seed_options(sim)
    _loop_options(sim)
    sim.add_argument(
        "--seed", type=model_number(SimConfig, "random_seed"), help="random seed (default 0)"
    )
    sim.add_argument("--out", type=path_arg, help="run folder (default runs/simulate-DATE-TIME)")
    sim.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    sim.add_argument("--no-figures", action="store_true", help="skip the figures")
    sim.add_argument("--json", action="store_true", help="print summary.json instead of text")
    sim.set_defaults(func=run)


def _seed_options(sim: argparse.ArgumentParser) -> None:
    """The seed law's gains, times and wall-distance estimate."""
    seed = SeedParams
    sim.add_argument(
        "--k13",
        type=model_number(seed, "k13"),
        help=f"gain on h13 (default {default(seed, 'k13'):g})",
    )
    sim.add_argument(
        "--k33",
        type=model_number(seed, "k33"),
        help=f"gain on h33 (default {default(seed, 'k33'):g})",
    )
    sim.add_argument(
        "--t1",
        type=model_number(seed, "t1_s"),
        metavar="SECONDS",
        help=f"T1 (default {default(seed, 't1_s'):g} s)",
    )
    sim.add_argument(
        "--t2",
        type=model_number(seed, "t2_s"),
        metavar="SECONDS",
        help=f"T2 (default {default(seed, 't2_s'):g} s)",
    )
    sim.add_argument("--psi-rate", choices=["model", "difference"], help="how dpsi/dt is had")
    sim.add_argument(
        "--wall-distance",
        type=model_number(SceneConfig, "wall_distance_m"),
        metavar="M",
        help="true wall distance (sim)",
    )
    sim.add_argument(
        "--wall-estimate",
        type=model_number(seed, "wall_distance_estimate_m"),
        metavar="M",
        help="the seed law's estimate of the wall distance",
    )


def _loop_options(sim: argparse.ArgumentParser) -> None:
    """Rate, delay, time limit and the model fidelity's noise."""
    sim.add_argument(
        "--rate",
        type=model_number(LoopConfig, "rate_hz"),
        metavar="HZ",
        help=f"loop rate (default {default(LoopConfig, 'rate_hz'):g})",
    )
    sim.add_argument(
        "--delay",
        type=model_number(LoopConfig, "delay_samples"),
        metavar="SAMPLES",
        help=f"command delay (default {default(LoopConfig, 'delay_samples')})",
    )
    sim.add_argument(
        "--duration",
        type=model_number(LoopConfig, "duration_s"),
        metavar="SECONDS",
        help=f"time limit (default {default(LoopConfig, 'duration_s'):g})",
    )
    sim.add_argument(
        "--noise-h",
        type=model_number(NoiseConfig, "homography_px"),
        metavar="PX",
        help="homography corner noise",
    )
    sim.add_argument(
        "--noise-epipole",
        type=model_number(NoiseConfig, "epipole_px"),
        metavar="PX",
        help="epipole noise",
    )


def overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The config tables the simulate flags set (only flags that were given)."""
    o: dict[str, Any] = {}

    def put(path: str, value: Any) -> None:
        if value is None:
            return
        node = o
        *heads, last = path.split(".")
        for h in heads:
            node = node.setdefault(h, {})
        node[last] = value

    put("start", args.start)
    put("fidelity", args.fidelity)
    put("vision.epipoles", args.epipoles)
    put("scene.rig", True if args.rig else None)
    put("controller.name", args.controller)
    put("controller.seed.k13", args.k13)
    put("controller.seed.k33", args.k33)
    put("controller.seed.t1_s", args.t1)
    put("controller.seed.t2_s", args.t2)
    put("controller.seed.psi_rate", args.psi_rate)
    put("controller.seed.wall_distance_estimate_m", args.wall_estimate)
    put("scene.wall_distance_m", args.wall_distance)
    put("loop.rate_hz", args.rate)
    put("loop.delay_samples", args.delay)
    put("loop.duration_s", args.duration)
    put("noise.homography_px", args.noise_h)
    put("noise.epipole_px", args.noise_epipole)
    put("random_seed", args.seed)
    o.update(world_overrides(args))
    return o


def print_summary(s: dict[str, Any], out: Path) -> None:
    """The summary of a simulated run, as the few lines ``hbvs simulate`` prints."""
    st = s["start"]
    fp, fe = s["final_pose"], s["final_error"]
    case = f", case {s['case']}" if s.get("case") else ""
    world = f", {s['world']} world" if s.get("world", "kinematic") != "kinematic" else ""
    print(
        f"{s['controller']} controller, {s['fidelity']} fidelity{world}, {s['rate_hz']:g} Hz, "
        f"delay {s['delay_samples']} sample(s)"
    )
    print(f"start  ({st['x_m']:.3f} m, {st['z_m']:.3f} m, {st['phi_deg']:.1f} deg){case}")
    print(
        f"ended  {s['stop_reason']} after {s['sim_time_s']:.1f} s ({s['iterations']} steps): "
        f"{s['message']}"
    )
    verdict = "target reached" if s["reached_target"] else "target NOT reached"
    print(
        f"final  ({fp['x_m']:.4f} m, {fp['z_m']:.4f} m, {fp['phi_deg']:.3f} deg); error "
        f"{fe['position_m'] * 1000:.2f} mm, {fe['heading_deg']:.3f} deg: {verdict}"
    )
    print(f"run folder: {out}")


def output_plan(args: argparse.Namespace, config: SimConfig) -> OutputPlan:
    """The run's outputs, checked before any work, beside what no output may touch:
    ``--config`` and the scene's texture and target image files.
    """
    from hbvs.core.errors import ConfigError
    from hbvs.record.plan import OutputPlan
    from hbvs.sim.build import check_engine

    if args.record is not None and config.fidelity != "image":
        raise ConfigError("--record saves camera frames: it needs --fidelity image")
    check_engine(config)
    inputs = [args.config, config.scene.target_image]
    if config.scene.texture != "newspaper":
        inputs.append(config.scene.texture)
    return OutputPlan.of(args, inputs).check()


def run(args: argparse.Namespace) -> int:
    """``hbvs simulate``."""
    from hbvs.cli.configs import resolve_flags
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.sim.run import simulate

    config = resolve_flags(args.config, overrides(args))
    plan = output_plan(args, config)
    show = args.progress or (sys.stderr.isatty() and not args.json)
    with claim_run_dir(plan.out, "simulate", plan.overwrite, **plan.reads) as run_dir:
        out = run_dir.path
        summary = simulate(
            config,
            out,
            figures=not args.no_figures,
            video=args.video,
            progress=show,
            record=args.record,
            observers=recorders(args),
        )
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        print_summary(summary, out)
    return 0 if summary["reached_target"] else EXIT_NOT_REACHED
