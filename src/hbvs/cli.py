"""The ``hbvs`` command.

Errors a user can cause end in one line on stderr and a non-zero exit status, never a traceback:
2 for a malformed command line, 1 for anything else (a bad file or value, an unusable image).
``hbvs simulate`` exits 0 when the robot reached the target and 3 when the run ended without it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any, NoReturn

from hbvs import __version__
from hbvs.errors import ConfigError, HbvsError, InputError

#: Exit status of a simulation that ran but did not reach the target.
EXIT_NOT_REACHED = 3
#: Options whose value is a comma-separated list of numbers that may start with a minus sign.
_NUMBER_LIST_OPTIONS = ("--start",)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _join_negative_values(argv: Sequence[str]) -> list[str]:
    """Let ``--start -0.1,-0.4,20`` through: argparse would take ``-0.1,...`` for an option."""
    out: list[str] = []
    it = iter(argv)
    for token in it:
        if token in _NUMBER_LIST_OPTIONS:
            value = next(it, None)
            out.append(token if value is None else f"{token}={value}")
        else:
            out.append(token)
    return out


def parse_start(text: str) -> dict[str, float]:
    """``"X,Z,PHI_DEG"`` (metres, metres, degrees) -> the ``[start]`` table."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"--start needs three numbers X,Z,PHI_DEG (metres, metres, degrees), got {text!r}"
        )
    return dict(zip(("x_m", "z_m", "phi_deg"), values, strict=True))


def _positive(kind: type) -> Any:
    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not value > 0 or (isinstance(value, float) and not math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
        return value

    return convert


def _non_negative(kind: type) -> Any:
    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not value >= 0 or (isinstance(value, float) and not math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"must be zero or more, got {text!r}")
        return value

    return convert


def _new_run_dir(command: str) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / f"{command}-{stamp}"
    candidate, n = base, 1
    while candidate.exists():
        n += 1
        candidate = base.with_name(f"{base.name}-{n}")
    return candidate


def _prepare_out_dir(out: Path | None, command: str, overwrite: bool) -> Path:
    out = _new_run_dir(command) if out is None else out
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output path {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise ConfigError(
            f"output folder {out} is not empty: choose another --out or add --overwrite"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the output folder {out}: {exc.strerror}") from None
    return out


def _simulate_overrides(args: argparse.Namespace) -> dict[str, Any]:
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
    return o


def _print_summary(s: dict[str, Any], out: Path) -> None:
    st = s["start"]
    fp, fe = s["final_pose"], s["final_error"]
    case = f", case {s['case']}" if s.get("case") else ""
    print(
        f"{s['controller']} controller, {s['fidelity']} fidelity, {s['rate_hz']:g} Hz, "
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


def cmd_simulate(args: argparse.Namespace) -> int:
    """``hbvs simulate``."""
    from hbvs.config import resolve_config
    from hbvs.sim.run import simulate

    config = resolve_config(args.config, _simulate_overrides(args))
    out = _prepare_out_dir(args.out, "simulate", args.overwrite)
    show = args.progress or (sys.stderr.isatty() and not args.json)
    summary = simulate(
        config,
        out,
        figures=not args.no_figures,
        video=args.video,
        progress=show,
        record=args.record,
    )
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_summary(summary, out)
    return 0 if summary["reached_target"] else EXIT_NOT_REACHED


def cmd_plot(args: argparse.Namespace) -> int:
    """``hbvs plot``: redraw the figures of a run folder."""
    from hbvs.report import make_figures

    for path in make_figures(args.run_dir):
        print(path)
    return 0


def _finite_or_none(value: float) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


def estimate_report(est: Any, camera: Any, calibrated: bool, source: str) -> dict[str, Any]:
    """The JSON document of ``hbvs estimate`` for one estimate."""
    m = est.measurement
    reasons: dict[str, str] = {}
    doc: dict[str, Any] = {
        "valid": m.valid,
        "H_pixels": est.H_pixels.tolist() if est.H_pixels is not None else None,
        "matches": est.fit.matches if est.fit is not None else len(est.matches or ()),
        "inliers": est.fit.n_inliers if est.fit is not None else 0,
        "inlier_ratio": est.fit.inlier_ratio if est.fit is not None else 0.0,
        "rms_px": est.fit.rms_px if est.fit is not None else None,
        "h13": _finite_or_none(m.h13),
        "h33": _finite_or_none(m.h33),
        "principal_point": list(camera.principal_point),
        "epipoles_source": source if calibrated else None,
    }
    if not calibrated:
        why = "needs --calibration (the intrinsics)"
        for key in ("e_cx", "e_tx", "psi_deg", "pose_scaled", "wall_tilt_deg"):
            doc[key] = None
            reasons[key] = why
    else:
        for key, value in (("e_cx", m.e_cx), ("e_tx", m.e_tx), ("psi_deg", math.degrees(m.psi))):
            doc[key] = _finite_or_none(value)
            if doc[key] is None:
                reasons[key] = m.epipole_reason or "undefined"
        ps = m.pose_scaled
        doc["pose_scaled"] = (
            {"x_over_d": ps.x_over_d, "z_over_d": ps.z_over_d, "phi_deg": math.degrees(ps.phi)}
            if ps is not None
            else None
        )
        if ps is None:
            reasons["pose_scaled"] = m.reason or "undefined"
        doc["wall_tilt_deg"] = math.degrees(est.wall_tilt) if est.wall_tilt is not None else None
    doc["reasons"] = reasons
    return doc


def cmd_estimate(args: argparse.Namespace) -> int:
    """``hbvs estimate``."""
    import cv2

    from hbvs.camera import Camera, load_camera
    from hbvs.imageio import read_image
    from hbvs.vision.draw import draw_estimate
    from hbvs.vision.estimator import EstimatorParams, estimate_pair
    from hbvs.vision.features import FeatureParams

    target = read_image(args.target)
    current = read_image(args.current)
    calibrated = args.calibration is not None
    if calibrated:
        camera = load_camera(args.calibration)
        camera.check_image_size(target.shape[1], target.shape[0], "target image")
    else:
        if target.shape[:2] != current.shape[:2]:
            raise InputError(
                f"the images differ in size ({target.shape[1]}x{target.shape[0]} and "
                f"{current.shape[1]}x{current.shape[0]}): use images of one camera"
            )
        camera = Camera.from_fov(target.shape[1], target.shape[0], 60.0)
    params = EstimatorParams(
        features=FeatureParams(detector=args.detector),
        epipoles=args.epipoles if calibrated else "homography",
        refine_passes=args.refine,
        wall_tilt_deg=args.wall_tilt,
    )
    est = estimate_pair(target, current, camera, params)
    doc = estimate_report(est, camera, calibrated, args.epipoles)
    if args.draw is not None:
        picture = draw_estimate(
            target,
            current,
            est.matches,
            est.fit.inliers if est.fit else None,
            est.H_pixels,
            camera.corners(),
        )
        if not cv2.imwrite(str(args.draw), picture):
            raise InputError(f"cannot write the drawing to {args.draw}")
        doc["drawing"] = str(args.draw)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        _print_estimate(doc)
    return 0


def _print_estimate(doc: dict[str, Any]) -> None:
    print(
        f"matches {doc['matches']}, inliers {doc['inliers']} ({doc['inlier_ratio']:.0%}), "
        f"RMS {doc['rms_px']:.2f} px"
    )
    print(f"h13 {doc['h13']:.3f} px, h33 {doc['h33']:.5f}")
    for key, unit in (("e_cx", " px"), ("e_tx", " px"), ("psi_deg", " deg")):
        value = doc[key]
        shown = f"{value:.3f}{unit}" if value is not None else f"- ({doc['reasons'][key]})"
        print(f"{key} {shown}")
    ps = doc["pose_scaled"]
    if ps is not None:
        print(
            f"pose / d: x {ps['x_over_d']:.4f}, z {ps['z_over_d']:.4f}, phi {ps['phi_deg']:.3f} deg"
            f" (wall turned {doc['wall_tilt_deg']:.1f} deg)"
        )
    if "drawing" in doc:
        print(f"drawing: {doc['drawing']}")


def parse_board(text: str) -> tuple[int, int]:
    """``"9x6"`` -> ``(9, 6)`` inner corners."""
    parts = text.lower().split("x")
    try:
        cols, rows = (int(p) for p in parts)
    except ValueError:
        cols = rows = 0
    if len(parts) != 2 or cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError(
            f"--board needs inner corners as COLSxROWS, e.g. 9x6, got {text!r}"
        )
    return cols, rows


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``hbvs calibrate``."""
    from hbvs.calibration import calibrate
    from hbvs.camera import save_camera

    result = calibrate(args.images, args.board, args.square, fix_aspect=args.fix_aspect)
    save_camera(result.camera, args.out, args.format, {"avg_reprojection_error": result.rms_px})
    cam = result.camera
    doc = {
        "out": str(args.out),
        "rms_px": result.rms_px,
        "fx": cam.K[0, 0],
        "fy": cam.K[1, 1],
        "cx": cam.K[0, 2],
        "cy": cam.K[1, 2],
        "distortion": cam.dist.tolist(),
        "image_size": [cam.width, cam.height],
        "per_view_px": result.per_view_px,
        "board_not_found": result.not_found,
    }
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"views used {len(result.per_view_px)}, board not found in {len(result.not_found)}")
    for name in result.not_found:
        print(f"  not found: {name}")
    print(f"RMS reprojection error {result.rms_px:.3f} px")
    for name, err in result.per_view_px.items():
        print(f"  {err:6.3f} px  {name}")
    print(
        f"fx {cam.K[0, 0]:.2f}, fy {cam.K[1, 1]:.2f}, cx {cam.K[0, 2]:.2f}, cy {cam.K[1, 2]:.2f} px"
    )
    print(f"written: {args.out}")
    return 0


def parse_grid(text: str) -> tuple[int, int, int]:
    """``"NX,NZ,NPHI"`` -> three positive counts."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or min(values) < 1:
        raise argparse.ArgumentTypeError(f"--grid needs NX,NZ,NPHI (three counts), got {text!r}")
    return values  # type: ignore[return-value]


def cmd_sweep(args: argparse.Namespace) -> int:
    """``hbvs sweep``."""
    import time

    from tqdm import tqdm

    from hbvs.config import read_toml, resolve_config
    from hbvs.sweep import (
        Workspace,
        execute,
        make_tasks,
        parse_variants,
        sample_starts,
        table,
        write_outputs,
    )

    if args.samples is None and args.grid is None:
        raise ConfigError("give --samples N (random starts) or --grid NX,NZ,NPHI")
    base: dict[str, Any] = read_toml(args.config) if args.config is not None else {}
    base = {
        **base,
        "fidelity": args.fidelity,
        "loop": {**base.get("loop", {}), "duration_s": args.duration},
    }
    config = resolve_config(overrides=base)  # validated once here
    starts = sample_starts(config, Workspace(), args.samples, args.grid, args.seed)
    if not starts:
        raise ConfigError("no start pose of the workspace has the target in view")
    variants = parse_variants(args.controllers.split(","), args.epipoles.split(","))
    tasks = make_tasks(
        config.model_dump(mode="json", exclude_none=True), variants, starts, args.seeds
    )
    out = _prepare_out_dir(args.out, "sweep", args.overwrite)
    bar = tqdm(total=len(tasks), unit="run", disable=args.json or not sys.stderr.isatty())
    started = time.perf_counter()
    rows = execute(tasks, args.workers, args.scheduler, on_result=lambda r: bar.update(1))
    bar.close()
    meta = {
        "fidelity": args.fidelity,
        "starts": len(starts),
        "seeds": args.seeds,
        "runs": len(rows),
        "workers": args.workers or os.cpu_count(),
        "scheduler": args.scheduler,
        "wall_time_s": time.perf_counter() - started,
    }
    summary = write_outputs(out, rows, meta)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(table(summary))
        print(f"{len(rows)} runs in {meta['wall_time_s']:.1f} s; results in {out}")
    return 0


def _robot_model(args: argparse.Namespace) -> Any:
    from hbvs.robot.diffdrive import DiffDrive

    return DiffDrive.epuck2() if getattr(args, "epuck2", False) else DiffDrive.epuck1()


def cmd_drive(args: argparse.Namespace) -> int:
    """``hbvs drive``: move the robot for a while, then stop it (a link check)."""
    import time

    from hbvs.session import parse_robot

    robot = _robot_model(args)
    drive, link = parse_robot(args.robot, args.protocol, args.baud, robot)
    try:
        v, w = drive.limit(args.v, args.w)
        if (v, w) != (args.v, args.w):
            print(f"limited to v {v:+.4f} m/s, w {w:+.4f} rad/s (wheel limit)")
        drive.apply(v, w, args.seconds)
        left, right = robot.to_steps(v, w)
        print(
            f"driving: v {v:+.4f} m/s, w {w:+.4f} rad/s = wheels {left:+.0f}, {right:+.0f} steps/s"
        )
        if link is not None:
            print(f"the robot reports wheel speeds {link.get_speed()}")
        time.sleep(args.seconds)
    finally:
        drive.stop()
        if link is not None:
            link.close()
    print("stopped")
    return 0


#: The e-puck camera window ``hbvs run --camera epuck`` asks for: grey, 80x50, zoom 8 (4000 bytes).
EPUCK_WINDOW = (0, 80, 50, 8)


def _camera_source(spec: str, link: Any = None, fresh: bool = True) -> Any:
    from hbvs.sources import FolderSource, LatestFrame, open_camera

    src = open_camera(spec, link)
    if spec == "epuck" and link is not None:
        link.set_camera(*EPUCK_WINDOW)
    return src if isinstance(src, FolderSource) or not fresh else LatestFrame(src)


def cmd_capture_target(args: argparse.Namespace) -> int:
    """``hbvs capture-target``: grab a frame, check it has texture enough, save it."""
    import cv2

    from hbvs.vision.features import FeatureParams, detect

    source = _camera_source(args.camera, fresh=False)
    try:
        for _ in range(args.skip):  # let auto exposure settle
            source.read()
        _, image = source.read()
    finally:
        source.close()
    n = len(detect(image, FeatureParams()))
    if n < args.min_features:
        raise InputError(
            f"refusing this target: {n} SIFT features, need {args.min_features}; point the camera "
            "at a textured, well-lit view (a newspaper on the wall works) and try again"
        )
    if not cv2.imwrite(str(args.out), image):
        raise InputError(f"cannot write {args.out}")
    print(f"target saved: {args.out} ({image.shape[1]}x{image.shape[0]}, {n} features)")
    return 0


def _run_config(args: argparse.Namespace) -> Any:
    from hbvs.config import resolve_config

    over: dict[str, Any] = {}
    if args.controller:
        over["controller"] = {"name": args.controller}
    if args.rate:
        over["loop"] = {"rate_hz": args.rate}
    if args.duration:
        over.setdefault("loop", {})["duration_s"] = args.duration
    return resolve_config(args.config, over)


def cmd_run(args: argparse.Namespace) -> int:
    """``hbvs run``: home a real robot."""
    from hbvs.camera import load_camera
    from hbvs.imageio import read_image
    from hbvs.session import CameraSensor, parse_robot, run_session, status_line
    from hbvs.sources import FrameRecorder
    from hbvs.vision.tracking import make_estimator

    config = _run_config(args)
    camera = load_camera(args.calibration)
    target = read_image(args.target)
    estimator = make_estimator(target, camera, config.vision)  # checks the target first
    out = _prepare_out_dir(args.out, "run", args.overwrite)
    robot = _robot_model(args)
    drive, link = parse_robot(args.robot, args.protocol, args.baud, robot)
    source = None
    recorder = FrameRecorder(args.record) if args.record else None
    try:
        source = _camera_source(args.camera, link)
        sensor = CameraSensor(source, estimator, recorder)
        from hbvs.session import make_controller

        controller = make_controller(config, camera)
        hook = status_line() if not args.json else None
        summary = run_session(config, sensor, controller, drive, out, realtime=True, on_step=hook)
    finally:
        drive.stop()
        if source is not None:
            source.close()
        if recorder is not None:
            recorder.close()
        if link is not None:
            link.close()
    if not args.json:
        print(file=sys.stderr)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"ended {summary['stop_reason']} after {summary['run_time_s']:.1f} s: "
            f"{summary['message']}"
        )
        print(f"run folder: {out}")
    return 0 if summary["converged"] else EXIT_NOT_REACHED


def cmd_replay(args: argparse.Namespace) -> int:
    """``hbvs replay``: estimates and commands for recorded frames, offline."""
    from hbvs.camera import load_camera
    from hbvs.imageio import read_image
    from hbvs.robot.epuck import DryRunDrive
    from hbvs.session import CameraSensor, make_controller, run_session
    from hbvs.sources import FolderSource
    from hbvs.vision.tracking import make_estimator

    config = _run_config(args)
    camera = load_camera(args.calibration)
    estimator = make_estimator(read_image(args.target), camera, config.vision)
    source = FolderSource(args.frames, config.loop.rate_hz)
    out = _prepare_out_dir(args.out, "replay", args.overwrite)
    sensor = CameraSensor(source, estimator)
    summary = run_session(
        config,
        sensor,
        make_controller(config, camera),
        DryRunDrive(config.robot.drive()),
        out,
        realtime=False,
    )
    summary["frames"] = sensor.frames
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"{sensor.frames} frames replayed, ended {summary['stop_reason']}; "
            f"log: {out / 'log.csv'}"
        )
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """``hbvs bench``."""
    from hbvs.bench import format_bench, run_bench

    res = run_bench(args.frames, args.threads)
    print(json.dumps(res, indent=2) if args.json else format_bench(res))
    return 0


def cmd_config(args: argparse.Namespace) -> int:
    """``hbvs config``: print the default (or a file's resolved) configuration as TOML."""
    from hbvs.config import dump_config, resolve_config

    print(dump_config(resolve_config(args.config)), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``hbvs`` argument parser."""
    parser = _Parser(
        prog="hbvs",
        description="Homography-based visual servoing for wheeled robots: simulate, estimate, "
        "calibrate, sweep, and run on a robot.",
    )
    parser.add_argument("--version", action="version", version=f"hbvs {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = sub.add_parser(
        "simulate",
        help="simulate a homing run and write its log, figures and summary",
        description="Simulate a homing run. Defaults: the report's start (0.12 m, -0.40 m, "
        "20 deg), wall 0.5 m ahead of the target, 640x480 camera with a 60 deg horizontal "
        "field of view, rendered images through the real vision front end, seed controller. "
        "Exit status 0: target reached; 3: not reached.",
    )
    sim.add_argument("--config", type=Path, help="TOML file with any part of the configuration")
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
    sim.add_argument("--video", type=Path, metavar="OUT.mp4", help="write a video of the run")
    sim.add_argument(
        "--record", type=Path, metavar="DIR", help="save frames, target and calibration (replay)"
    )
    sim.add_argument(
        "--progress", action="store_true", help="show a progress bar (default: on a terminal)"
    )
    sim.add_argument(
        "--controller",
        choices=["fov_homing", "improved", "seed"],
        help="fov_homing (default; alias improved) or the report's seed law",
    )
    sim.add_argument("--k13", type=_positive(float), help="gain on h13 (default 4)")
    sim.add_argument("--k33", type=_positive(float), help="gain on h33 (default 2)")
    sim.add_argument("--t1", type=_positive(float), metavar="SECONDS", help="T1 (default 10 s)")
    sim.add_argument("--t2", type=_positive(float), metavar="SECONDS", help="T2 (default 30 s)")
    sim.add_argument("--psi-rate", choices=["model", "difference"], help="how dpsi/dt is had")
    sim.add_argument(
        "--wall-distance", type=_positive(float), metavar="M", help="true wall distance (sim)"
    )
    sim.add_argument(
        "--wall-estimate",
        type=_positive(float),
        metavar="M",
        help="the controller's estimate of the wall distance",
    )
    sim.add_argument("--rate", type=_positive(float), metavar="HZ", help="loop rate (default 10)")
    sim.add_argument(
        "--delay", type=_non_negative(int), metavar="SAMPLES", help="command delay (default 1)"
    )
    sim.add_argument(
        "--duration", type=_positive(float), metavar="SECONDS", help="time limit (default 60)"
    )
    sim.add_argument(
        "--noise-h", type=_non_negative(float), metavar="PX", help="homography corner noise"
    )
    sim.add_argument(
        "--noise-epipole", type=_non_negative(float), metavar="PX", help="epipole noise"
    )
    sim.add_argument("--seed", type=_non_negative(int), help="random seed (default 0)")
    sim.add_argument("--out", type=Path, help="run folder (default runs/simulate-DATE-TIME)")
    sim.add_argument("--overwrite", action="store_true", help="reuse a non-empty --out folder")
    sim.add_argument("--no-figures", action="store_true", help="skip the figures")
    sim.add_argument("--json", action="store_true", help="print summary.json instead of text")
    sim.set_defaults(func=cmd_simulate)

    est = sub.add_parser(
        "estimate",
        help="estimate the homography and epipoles between a target and a current image",
        description="Match a current image against a target image: robust homography, h13 and "
        "h33, and with a calibration the epipoles, psi and the pose up to the wall distance.",
    )
    est.add_argument("target", type=Path, help="the target image")
    est.add_argument("current", type=Path, help="the current image")
    est.add_argument("--calibration", type=Path, help="camera calibration (OpenCV or ROS YAML)")
    est.add_argument(
        "--epipoles",
        choices=["homography", "fundamental", "rig"],
        default="homography",
        help="epipole source (default: homography)",
    )
    est.add_argument("--detector", choices=["sift", "orb"], default="sift")
    est.add_argument(
        "--refine",
        type=_non_negative(int),
        default=1,
        metavar="N",
        help="rectify-and-rematch passes (default 1: accurate on oblique views)",
    )
    est.add_argument(
        "--wall-tilt",
        type=float,
        default=0.0,
        metavar="DEG",
        help="prior on the wall's turn about the vertical (default 0: facing the target)",
    )
    est.add_argument("--draw", type=Path, metavar="OUT.png", help="draw matches and outline")
    est.add_argument("--json", action="store_true", help="print JSON")
    est.set_defaults(func=cmd_estimate)

    cal = sub.add_parser(
        "calibrate",
        help="calibrate a camera from chessboard views",
        description="Intrinsic calibration (OpenCV calibrateCamera) from views of a chessboard.",
    )
    cal.add_argument("images", type=Path, nargs="+", help="views of the board")
    cal.add_argument(
        "--board",
        type=parse_board,
        required=True,
        metavar="COLSxROWS",
        help="inner corners, e.g. 9x6",
    )
    cal.add_argument(
        "--square", type=_positive(float), required=True, metavar="M", help="square side, metres"
    )
    cal.add_argument("--out", type=Path, required=True, help="calibration file to write")
    cal.add_argument("--format", choices=["opencv", "ros"], default="opencv")
    cal.add_argument("--fix-aspect", action="store_true", help="keep fx / fy = 1")
    cal.add_argument("--json", action="store_true", help="print JSON")
    cal.set_defaults(func=cmd_calibrate)

    sw = sub.add_parser(
        "sweep",
        help="many runs over a workspace of start poses: success rates and convergence maps",
        description="Run controllers from many start poses (x in [-0.25, 0.25] m, z in "
        "[-0.80, -0.20] m, phi in [-30, 30] deg, where the central half of the target image "
        "is in view) times noise seeds. Writes runs.csv, summary.json and maps; prints a table.",
    )
    sw.add_argument("--controllers", default="fov_homing,seed", help="comma-separated names")
    sw.add_argument(
        "--epipoles", default="homography", help="epipole sources for the seed, comma-separated"
    )
    sw.add_argument("--fidelity", choices=["model", "points", "image"], default="points")
    sw.add_argument("--samples", type=_positive(int), metavar="N", help="random starts")
    sw.add_argument("--grid", type=parse_grid, metavar="NX,NZ,NPHI", help="a grid of starts")
    sw.add_argument("--seeds", type=_positive(int), default=1, metavar="K", help="noise seeds")
    sw.add_argument("--seed", type=_non_negative(int), default=0, help="seed of the start draw")
    sw.add_argument("--duration", type=_positive(float), default=120.0, metavar="SECONDS")
    sw.add_argument("--workers", type=_positive(int), help="local processes (default: all cores)")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786")
    sw.add_argument("--config", type=Path, help="TOML file for everything else")
    sw.add_argument("--out", type=Path, help="output folder (default runs/sweep-DATE-TIME)")
    sw.add_argument("--overwrite", action="store_true")
    sw.add_argument("--json", action="store_true", help="print summary.json")
    sw.set_defaults(func=cmd_sweep)

    def robot_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--robot", required=True, help="epuck:PORT, dry-run or ros2:TOPIC")
        p.add_argument("--protocol", choices=["ascii", "binary"], default="ascii")
        p.add_argument("--baud", type=_positive(int), default=115200)
        p.add_argument("--epuck2", action="store_true", help="e-puck2 limits (1100 steps/s)")

    dr = sub.add_parser("drive", help="drive the robot for a few seconds, then stop (link check)")
    robot_options(dr)
    dr.add_argument("--v", type=float, default=0.0, help="linear speed, m/s")
    dr.add_argument("--w", type=float, default=0.0, help="turn rate, rad/s (left positive)")
    dr.add_argument("--seconds", type=_positive(float), default=1.0)
    dr.set_defaults(func=cmd_drive)

    ct = sub.add_parser("capture-target", help="grab a target image from the camera")
    ct.add_argument("--camera", required=True, help="device index, file, URL, pipeline or folder")
    ct.add_argument("--out", type=Path, required=True)
    ct.add_argument("--min-features", type=_positive(int), default=200)
    ct.add_argument("--skip", type=_non_negative(int), default=5, help="frames to let settle")
    ct.set_defaults(func=cmd_capture_target)

    def run_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--target", type=Path, required=True, help="the target image")
        p.add_argument("--calibration", type=Path, required=True, help="camera calibration")
        p.add_argument("--controller", choices=["fov_homing", "improved", "seed"])
        p.add_argument("--config", type=Path, help="TOML file (controller, vision, loop)")
        p.add_argument("--rate", type=_positive(float), metavar="HZ")
        p.add_argument("--duration", type=_positive(float), metavar="SECONDS")
        p.add_argument("--out", type=Path)
        p.add_argument("--overwrite", action="store_true")
        p.add_argument("--json", action="store_true")

    rn = sub.add_parser("run", help="home a real robot to the target image")
    rn.add_argument("--camera", required=True, help="device index, file, URL, pipeline or epuck")
    robot_options(rn)
    run_options(rn)
    rn.add_argument("--record", type=Path, metavar="DIR", help="save the frames for replay")
    rn.set_defaults(func=cmd_run)

    rp = sub.add_parser("replay", help="estimates and commands for recorded frames, offline")
    rp.add_argument("frames", type=Path, help="folder of frames (timestamps.csv optional)")
    run_options(rp)
    rp.set_defaults(func=cmd_replay)

    bn = sub.add_parser(
        "bench",
        help="per-frame latency of the front ends and simulation speed on one core",
        description="Latency (median, p90) at 320x240 and 640x480 for SIFT every frame, ORB, "
        "tracking and a plain OpenCV baseline timed in the same run; simulated steps per second "
        "in model, points and image fidelity.",
    )
    bn.add_argument("--frames", type=_positive(int), default=30, help="frames per resolution")
    bn.add_argument("--threads", type=_positive(int), default=1, help="OpenCV threads")
    bn.add_argument("--json", action="store_true")
    bn.set_defaults(func=cmd_bench)

    config = sub.add_parser(
        "config", help="print the configuration (defaults, or a file's, resolved) as TOML"
    )
    config.add_argument("--config", type=Path, help="TOML file to resolve and check")
    config.set_defaults(func=cmd_config)

    plot = sub.add_parser("plot", help="redraw the figures of a run folder")
    plot.add_argument("run_dir", type=Path, help="a folder written by simulate or run")
    plot.set_defaults(func=cmd_plot)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hbvs`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(sys.argv[1:] if argv is None else argv))
    try:
        return int(args.func(args))
    except HbvsError as exc:
        print(f"hbvs {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"hbvs {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
