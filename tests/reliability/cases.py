"""The bad inputs: one :class:`Case` each, over every subcommand's inputs, values and outputs.

Each case is a command line run in a fresh copy of the workspace (``workspace.py``), an
expected exit status (2: the command line is malformed, argparse; 1: a bad input, value or
output path), a piece of the one line it must print, and optionally a setup that adds the bad
file first. Paths are relative to the workspace.
"""

from __future__ import annotations

import os
import shlex
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2

from .workspace import noise_png, write


@dataclass(frozen=True)
class Case:
    """One bad input."""

    id: str
    argv: tuple[str, ...]
    code: int
    match: str
    setup: Callable[[Path], object] | None = None


def case(
    id: str, argv: str | list[str], code: int, match: str, setup: Callable | None = None
) -> Case:
    return Case(id, tuple(shlex.split(argv) if isinstance(argv, str) else argv), code, match, setup)


# -- bad files -------------------------------------------------------------------------------

ROS = "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: {}\n"
K_OK = "[500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]"
ALIAS_BOMB = (
    'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    "b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
    "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\n"
    "d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
    "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\n"
    "f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n"
    "g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]\n"
    "h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]\n"
    "i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]\n"
    "image_width: 640\nimage_height: 480\n"
    "camera_matrix: {rows: 3, cols: 3, data: [500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]}\n"
)
OPENCV_SHORT = (
    "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
    "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500. ]\n"
)
CALIBRATIONS = {
    "strings": ROS.format('["a", 0, 319.5, 0, 500, 239.5, 0, 0, 1]'),
    "ragged": ROS.format("[[500, 0], [319.5], [0, 500, 239.5, 0, 0, 1]]"),
    "count": ROS.format("[500, 0, 319.5, 0, 500, 239.5, 0, 0]"),
    "declared": "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 2\n  cols: 3\n"
    f"  data: {K_OK}\n",
    "nan": ROS.format("[.nan, 0, 319.5, 0, 500, 239.5, 0, 0, 1]"),
    "inf_width": ROS.format(K_OK).replace("image_width: 640", "image_width: .inf"),
    "text_width": ROS.format(K_OK).replace("image_width: 640", "image_width: wide"),
    "negative_width": ROS.format(K_OK).replace("image_width: 640", "image_width: -640"),
    "scalar_matrix": "image_width: 640\nimage_height: 480\ncamera_matrix: 5\n",
    "dist_strings": ROS.format(K_OK) + "distortion_coefficients:\n  data: [a, b, c, d, e]\n",
    "list": "- 1\n- 2\n",
    "json_null": '{"image_width": 640, "image_height": 480, "camera_matrix": null}',
    "opencv_short": OPENCV_SHORT,
    "alias_bomb": ALIAS_BOMB,
    "empty": "",
    "bool_data": ROS.format("[true, 0, 319.5, 0, 500, 239.5, 0, 0, 1]"),
    "focal_absurd": ROS.format("[1.0e+300, 0, 319.5, 0, 1.0e+300, 239.5, 0, 0, 1]"),
    "centre_absurd": ROS.format("[500, 0, 1.0e+9, 0, 500, 239.5, 0, 0, 1]"),
}
CALIBRATION_MATCH = {
    "strings": "numbers only",
    "ragged": "numbers only",
    "count": "holds 8",
    "declared": "says 2x3",
    "nan": "finite",
    "inf_width": "image_width",
    "text_width": "image_width",
    "negative_width": "image_width",
    "scalar_matrix": "camera_matrix",
    "dist_strings": "distortion_coefficients",
    "list": "not a camera calibration",
    "json_null": "camera_matrix",
    "opencv_short": "malformed",
    "alias_bomb": "aliases",
    "empty": "not a camera calibration",
    "bool_data": "numbers only",
    "focal_absurd": "are not those of a 640x480 camera",
    "centre_absurd": "far outside",
}

CONFIGS = {
    "rate_nan": ("[loop]\nrate_hz = nan\n", "loop.rate_hz"),
    "rate_inf": ("[loop]\nrate_hz = inf\n", "loop.rate_hz"),
    "k_v_inf": ("[controller.fov_homing]\nk_v = inf\n", "k_v"),
    "max_steps_inf": ("[robot]\nmax_steps_per_s = inf\n", "max_steps_per_s"),
    "max_steps_huge": ("[robot]\nmax_steps_per_s = 1e12\n", "max_steps_per_s"),
    "k13_huge": ("[controller.seed]\nk13 = 1e9\n", "k13"),
    "v_max_huge": ("[controller.fov_homing]\nv_max_m_s = 300.0\n", "v_max_m_s"),
    "unknown_key": ("[loop]\nrat_hz = 2\n", "rat_hz"),
    "wrong_type": ("[camera]\nwidth = 'wide'\n", "camera.width"),
    "not_table": ("loop = 5\n", "loop"),
    "too_many_steps": ("[loop]\nrate_hz = 1000.0\nduration_s = 36000.0\n", "steps"),
    "texture_huge": (
        "[scene]\nwall_width_m = 20.0\nwall_height_m = 20.0\ntexture_px_per_m = 10000.0\n",
        "texture",
    ),
    "distortion_nan": ("[sensor]\ndistortion = [nan, 0.0, 0.0, 0.0, 0.0]\n", "distortion"),
    "occluder_out": ("[faults]\noccluder = [0.0, 0.0, 2.0, 2.0]\n", "occluder"),
    "seed_negative": ("random_seed = -1\n", "random_seed"),
    "seed_huge_float": ("random_seed = 1e300\n", "random_seed"),
    "mask_long": ("[vision]\nmask = [" + ", ".join(["[0, 0, 1, 1]"] * 300) + "]\n", "mask"),
    "deep_tables": ("[" + ".".join(f"t{k}" for k in range(40)) + "]\nx = 1\n", "nests"),
    "deep_arrays": ("x = " + "[" * 3000 + "]" * 3000 + "\n", "nest"),
    "huge_file": ("# " + "x" * 300_000 + "\n", "larger than"),
    "not_toml": ("[loop\nrate", "not valid TOML"),
    "float_overflow": ("[loop]\nrate_hz = 1e400\n", "loop.rate_hz"),
    "t1_after_t2": ("[controller.seed]\nt1_s = 50.0\n", "t1_s"),
    "lost_timeout_huge": ("[loop]\nlost_timeout_s = 1e9\n", "lost_timeout_s"),
    "wall_width_huge": ("[scene]\nwall_width_m = 1e6\n", "wall_width_m"),
    "fault_time_inf": ("[faults]\nexposure_jump_at_s = inf\n", "exposure_jump_at_s"),
    "int_5000_digits": ("[loop]\nrate_hz = " + "1" * 5000 + "\n", "number too long"),
}


def bad_calibration(kind: str) -> Callable[[Path], Path]:
    return lambda ws: write(ws / "bad.yaml", CALIBRATIONS[kind])


def bad_config(kind: str) -> Callable[[Path], Path]:
    return lambda ws: write(ws / "bad.toml", CONFIGS[kind][0])


def fifo(name: str) -> Callable[[Path], None]:
    return lambda ws: os.mkfifo(ws / name)


def folder(name: str) -> Callable[[Path], None]:
    return lambda ws: (ws / name).mkdir(parents=True)


def both(*setups: Callable[[Path], object]) -> Callable[[Path], None]:
    def run(ws: Path) -> None:
        for s in setups:
            s(ws)

    return run


def hard_link(src: str, dst: str) -> Callable[[Path], None]:
    return lambda ws: os.link(ws / src, ws / dst)


def sym_link(src: str, dst: str) -> Callable[[Path], None]:
    return lambda ws: os.symlink(src, ws / dst)


def copy(src: str, dst: str) -> Callable[[Path], None]:
    return lambda ws: shutil.copyfile(ws / src, ws / dst)


def frames_with(csv_text: str) -> Callable[[Path], Path]:
    return lambda ws: write(ws / "frames" / "timestamps.csv", csv_text)


# -- simulate --------------------------------------------------------------------------------

SIM = "simulate --fidelity model --no-figures --out out "
SIMULATE = [
    case(f"simulate-{flag}-{value}", SIM + f"--{flag}={value}", 2, match)
    for flag, value, match in [
        ("rate", "nan", "finite"),
        ("rate", "inf", "finite"),
        ("rate", "-inf", "finite"),
        ("rate", "0", "positive"),
        ("rate", "-2", "positive"),
        ("rate", "1e9", "at most 1,000"),
        ("rate", "fast", "expected a number"),
        ("rate", "1e400", "finite"),
        ("duration", "nan", "finite"),
        ("duration", "1e12", "at most"),
        ("duration", "-1", "positive"),
        ("delay", "-1", "zero or more"),
        ("delay", "1.5", "whole number"),
        ("delay", "1000", "at most 100"),
        ("k13", "nan", "finite"),
        ("k13", "inf", "finite"),
        ("k13", "1e6", "at most"),
        ("k33", "-1", "positive"),
        ("t1", "inf", "finite"),
        ("t2", "0", "positive"),
        ("wall-distance", "nan", "finite"),
        ("wall-distance", "1e5", "at most"),
        ("wall-estimate", "inf", "finite"),
        ("noise-h", "nan", "finite"),
        ("noise-h", "-0.5", "zero or more"),
        ("noise-epipole", "1e300", "at most"),
        ("seed", "-1", "zero or more"),
        ("seed", "1e3", "whole number"),
        ("seed", str(2**64), "at most"),
        ("fidelity", "bogus", "invalid choice"),
        ("controller", "pid", "invalid choice"),
        ("epipoles", "bogus", "invalid choice"),
        ("psi-rate", "fast", "invalid choice"),
    ]
] + [
    case("simulate-start-nan", SIM + "--start nan,0,0", 2, "--start: expected three numbers"),
    case("simulate-start-inf", SIM + "--start 0.1,-0.4,inf", 2, "--start: expected three numbers"),
    case("simulate-start-two", SIM + "--start 0.1,-0.4", 2, "--start: expected three numbers"),
    case("simulate-start-text", SIM + "--start abc", 2, "--start: expected three numbers"),
    case("simulate-unknown-flag", SIM + "--frobnicate", 2, "unrecognized arguments"),
    case("simulate-start-far", SIM + "--start 100,0,0", 2, "start.x_m"),
    case("simulate-too-many-steps", SIM + "--rate 1000 --duration 36000", 2, "steps"),
    case("simulate-t1-after-t2", SIM + "--t1 50", 2, "t1_s"),
    case("simulate-phi-out-of-range", SIM + "--start=0.1,-0.4,400", 2, "start.phi_deg"),
    case("sweep-x-out-of-range", "sweep --samples 2 --x 0,100 --out s", 2, "--x needs LO,HI"),
    case("simulate-start-beyond-wall", SIM + "--start 0,0.6,0", 1, "cannot see the wall"),
    case("simulate-config-missing", SIM + "--config none.toml", 1, "not found"),
    case("simulate-config-folder", SIM + "--config keep", 1, "folder"),
    case("simulate-config-empty-path", [*shlex.split(SIM), "--config", ""], 2, "empty"),
    case(
        "simulate-config-binary",
        SIM + "--config bad.toml",
        1,
        "UTF-8",
        lambda ws: write(ws / "bad.toml", b"\xff\xfe\x00\x01"),
    ),
    case("simulate-config-fifo", SIM + "--config pipe.toml", 1, "regular file", fifo("pipe.toml")),
    case("simulate-config-device", SIM + "--config /dev/zero", 1, "regular file"),
    *(
        case(f"simulate-config-{kind}", SIM + "--config bad.toml", 1, match, bad_config(kind))
        for kind, (_, match) in CONFIGS.items()
    ),
    case("simulate-out-file", SIM + "--out config.toml", 1, "not a folder"),
    case("simulate-out-not-empty", SIM + "--out keep", 1, "--overwrite"),
    case("simulate-out-empty-path", [*shlex.split(SIM), "--out", ""], 2, "empty"),
    case("simulate-out-proc", SIM + "--out /proc/hbvs-run", 1, "cannot create"),
    case(
        "simulate-out-holds-config",
        SIM + "--out run --overwrite --config run/config.toml",
        1,
        "holds the input",
    ),
    case("simulate-out-under-file", SIM + "--out config.toml/run", 1, "cannot create"),
    case("simulate-video-extension", SIM + "--video run.avi", 1, ".avi is not supported"),
    case("simulate-video-folder", SIM + "--video clip.mp4", 1, "is a folder", folder("clip.mp4")),
    case("simulate-video-empty-path", [*shlex.split(SIM), "--video", ""], 2, "empty"),
    case("simulate-video-no-folder", SIM + "--video nowhere/run.mp4", 1, "does not exist"),
    case("simulate-video-proc", SIM + "--video /proc/run.mp4", 1, "not writable"),
    case("simulate-video-no-extension", SIM + "--video run", 1, "give a file name ending .mp4"),
    case("simulate-record-model", SIM + "--record rec", 1, "--fidelity image"),
    case(
        "simulate-record-not-empty",
        "simulate --fidelity image --no-figures --out out --record keep",
        1,
        "not empty",
    ),
    case(
        "simulate-record-file",
        "simulate --fidelity image --no-figures --out out --record config.toml",
        1,
        "not a folder",
    ),
    case(
        "simulate-record-proc",
        "simulate --fidelity image --no-figures --out out --record /proc/rec",
        1,
        "cannot create",
    ),
    case("simulate-record-empty-path", [*shlex.split(SIM), "--record", ""], 2, "empty"),
    case(
        "simulate-target-image-missing",
        "simulate --fidelity image --no-figures --out out --config bad.toml",
        1,
        "not found",
        lambda ws: write(ws / "bad.toml", "[scene]\ntarget_image = 'none.png'\n"),
    ),
    case(
        "simulate-texture-missing",
        "simulate --fidelity image --no-figures --out out --config bad.toml",
        1,
        "none.png",
        lambda ws: write(ws / "bad.toml", "[scene]\ntexture = 'none.png'\n"),
    ),
    case(
        "simulate-target-image-blank",
        "simulate --fidelity image --no-figures --out out --config bad.toml",
        1,
        "target image",
        both(
            lambda ws: noise_png(ws / "blank.png", value=128),
            lambda ws: write(ws / "bad.toml", "[scene]\ntarget_image = 'blank.png'\n"),
        ),
    ),
]

# -- estimate --------------------------------------------------------------------------------

EST = "estimate target.png current.png --calibration camera.yaml "
ESTIMATE = [
    case("estimate-target-missing", "estimate none.png current.png", 1, "image not found"),
    case("estimate-current-missing", "estimate target.png none.png", 1, "image not found"),
    case("estimate-target-not-image", "estimate config.toml current.png", 1, "not an image"),
    case(
        "estimate-target-empty",
        "estimate empty.png current.png",
        1,
        "empty",
        lambda ws: write(ws / "empty.png", b""),
    ),
    case("estimate-target-folder", "estimate keep current.png", 1, "folder"),
    case("estimate-target-empty-path", ["estimate", "", "current.png"], 2, "empty"),
    case(
        "estimate-current-truncated",
        "estimate target.png cut.png",
        1,
        "cut.png",
        lambda ws: write(ws / "cut.png", (ws / "current.png").read_bytes()[:200]),
    ),
    case("estimate-refine-4", EST + "--refine 4", 2, "at most 3"),
    case("estimate-refine-negative", EST + "--refine -1", 2, "zero or more"),
    case("estimate-refine-nan", EST + "--refine nan", 2, "whole number"),
    case("estimate-wall-tilt-nan", EST + "--wall-tilt nan", 2, "finite"),
    case("estimate-wall-tilt-inf", EST + "--wall-tilt inf", 2, "finite"),
    case("estimate-wall-tilt-90", EST + "--wall-tilt 90", 2, "less than 80"),
    case("estimate-wall-tilt-text", EST + "--wall-tilt abc", 2, "expected a number"),
    case("estimate-detector", EST + "--detector surf", 2, "invalid choice"),
    case("estimate-epipoles", EST + "--epipoles bogus", 2, "invalid choice"),
    case("estimate-draw-target", EST + "--draw target.png", 1, "input"),
    case("estimate-draw-current", EST + "--draw current.png", 1, "input"),
    case("estimate-draw-calibration", EST + "--draw camera.yaml", 1, ".yaml is not supported"),
    case("estimate-draw-extension", EST + "--draw out.xyz", 1, ".xyz is not supported"),
    case("estimate-draw-folder", EST + "--draw shot.png", 1, "is a folder", folder("shot.png")),
    case("estimate-draw-empty-path", [*shlex.split(EST), "--draw", ""], 2, "empty"),
    case("estimate-draw-no-folder", EST + "--draw nowhere/m.png", 1, "does not exist"),
    case("estimate-draw-proc", EST + "--draw /proc/m.png", 1, "not writable"),
    case(
        "estimate-draw-hard-link",
        EST + "--draw t.png",
        1,
        "input",
        hard_link("target.png", "t.png"),
    ),
    case(
        "estimate-draw-symlink", EST + "--draw c.png", 1, "input", sym_link("current.png", "c.png")
    ),
    case("estimate-draw-fifo", EST + "--draw p.png", 1, "regular file", fifo("p.png")),
    case(
        "estimate-calibration-missing",
        "estimate target.png current.png --calibration x.yaml",
        1,
        "not found",
    ),
    case(
        "estimate-calibration-folder",
        "estimate target.png current.png --calibration keep",
        1,
        "folder",
    ),
    case(
        "estimate-calibration-fifo",
        "estimate target.png current.png --calibration p.yaml",
        1,
        "regular file",
        fifo("p.yaml"),
    ),
    case(
        "estimate-calibration-binary",
        "estimate target.png current.png --calibration bad.yaml",
        1,
        "not a text file",
        lambda ws: write(ws / "bad.yaml", bytes(range(256)) * 4),
    ),
    case(
        "estimate-calibration-huge",
        "estimate target.png current.png --calibration bad.yaml",
        1,
        "larger than",
        lambda ws: write(ws / "bad.yaml", "# " + "x" * 300_000 + "\n"),
    ),
    *(
        case(
            f"estimate-calibration-{kind}",
            "estimate target.png current.png --calibration bad.yaml",
            1,
            CALIBRATION_MATCH[kind],
            bad_calibration(kind),
        )
        for kind in CALIBRATIONS
    ),
    case(
        "estimate-sizes-differ",
        "estimate target.png small.png",
        1,
        "differ in size",
        lambda ws: noise_png(ws / "small.png", (240, 320)),
    ),
    case(
        "estimate-calibration-other-size",
        "estimate small.png current.png --calibration camera.yaml",
        1,
        "640x480",
        lambda ws: noise_png(ws / "small.png", (240, 320)),
    ),
]

# -- calibrate -------------------------------------------------------------------------------

V1, V2, V3 = "views/left01.jpg", "views/left02.jpg", "views/left03.jpg"
CAL = f"calibrate {V1} {V2} {V3} --board 9x6 --square 0.025 "
CALIBRATE = [
    case(
        "calibrate-same-view-3x",
        f"calibrate {V1} {V1} {V1} --board 9x6 --square 0.025 --out c.yaml",
        1,
        "only 1 of them distinct",
    ),
    case(
        "calibrate-repeat-leaves-2",
        f"calibrate {V1} {V2} {V1} --board 9x6 --square 0.025 --out c.yaml",
        1,
        "only 2 of them distinct",
    ),
    case(
        "calibrate-failure-keeps-old-file",
        f"calibrate {V1} {V1} {V1} --board 9x6 --square 0.025 --out camera.yaml --overwrite",
        1,
        "distinct",
    ),
    case(
        "calibrate-near-identical-copy",
        f"calibrate {V1} views/copy.png {V2} --board 9x6 --square 0.025 --out c.yaml",
        1,
        "only 2 of them distinct",
        lambda ws: cv2.imwrite(str(ws / "views" / "copy.png"), cv2.imread(str(ws / V1))),
    ),
    case("calibrate-out-view", CAL + f"--out {V1}", 1, ".jpg is not supported"),
    case("calibrate-out-extension", CAL + "--out c.txt", 1, ".txt is not supported"),
    case("calibrate-out-folder", CAL + "--out c.yaml", 1, "is a folder", folder("c.yaml")),
    case("calibrate-out-empty-path", [*shlex.split(CAL), "--out", ""], 2, "empty"),
    case("calibrate-out-no-folder", CAL + "--out nowhere/c.yaml", 1, "does not exist"),
    case("calibrate-out-proc", CAL + "--out /proc/c.yaml", 1, "not writable"),
    case("calibrate-ros-json", CAL + "--format ros --out c.json", 1, ".json is not supported"),
    case(
        "calibrate-out-is-view-link",
        f"calibrate {V1} {V2} views/v3.yaml --board 9x6 --square 0.025 --out views/v3.yaml",
        1,
        "input",
        hard_link(V3, "views/v3.yaml"),
    ),
    case("calibrate-board-by", CAL.replace("9x6", "9by6") + "--out c.yaml", 2, "COLSxROWS"),
    case("calibrate-board-small", CAL.replace("9x6", "1x6") + "--out c.yaml", 2, "COLSxROWS"),
    case("calibrate-board-huge", CAL.replace("9x6", "1000x6") + "--out c.yaml", 2, "COLSxROWS"),
    case("calibrate-board-three", CAL.replace("9x6", "9x6x2") + "--out c.yaml", 2, "COLSxROWS"),
    case("calibrate-square-zero", CAL.replace("0.025", "0") + "--out c.yaml", 2, "positive"),
    case("calibrate-square-nan", CAL.replace("0.025", "nan") + "--out c.yaml", 2, "finite"),
    case("calibrate-square-inf", CAL.replace("0.025", "inf") + "--out c.yaml", 2, "finite"),
    case("calibrate-square-huge", CAL.replace("0.025", "100") + "--out c.yaml", 2, "at most 10"),
    case("calibrate-format", CAL + "--format matlab --out c.yaml", 2, "invalid choice"),
    case(
        "calibrate-view-missing",
        f"calibrate {V1} {V2} {V3} views/none.jpg --board 9x6 --square 0.025 --out c.yaml",
        1,
        "not found",
    ),
    case(
        "calibrate-view-not-image",
        f"calibrate {V1} {V2} {V3} config.toml --board 9x6 --square 0.025 --out c.yaml",
        1,
        "not an image",
    ),
    case(
        "calibrate-view-folder",
        f"calibrate {V1} {V2} {V3} keep --board 9x6 --square 0.025 --out c.yaml",
        1,
        "folder",
    ),
    case(
        "calibrate-view-size",
        f"calibrate {V1} {V2} {V3} small.png --board 9x6 --square 0.025 --out c.yaml",
        1,
        "320x240",
        lambda ws: noise_png(ws / "small.png", (240, 320)),
    ),
    case("calibrate-wrong-board", CAL.replace("9x6", "7x7") + "--out c.yaml", 1, "found in 0 of 3"),
    case(
        "calibrate-two-views",
        f"calibrate {V1} {V2} --board 9x6 --square 0.025 --out c.yaml",
        1,
        "found in 2 of 2",
    ),
]

# -- sweep -----------------------------------------------------------------------------------

SW = "sweep --out out --workers 1 "
SWEEP = [
    case(f"sweep-{flag}-{value}", SW + f"--{flag} {value}", 2, match)
    for flag, value, match in [
        ("epipoles", "bogus", "unknown epipole source"),
        ("epipoles", "homography,,rig", "an empty epipole source name"),
        ("controllers", "pid", "unknown controller"),
        ("samples", "0", "positive"),
        ("samples", "1e9", "whole number"),
        ("samples", "1000000000", "at most"),
        ("samples", "nan", "whole number"),
        ("grid", "3,3", "NX,NZ,NPHI"),
        ("grid", "0,3,3", "NX,NZ,NPHI"),
        ("grid", "1000,1000,1000", "NX,NZ,NPHI"),
        ("seeds", "0", "positive"),
        ("seeds", "1000", "at most 100"),
        ("workers", "0", "positive"),
        ("workers", "100000", "at most"),
        ("duration", "nan", "finite"),
        ("duration", "1e9", "at most"),
        ("seed", "-1", "zero or more"),
        ("fidelity", "bogus", "invalid choice"),
    ]
] + [
    case(
        "sweep-controllers-empty",
        [*shlex.split(SW), "--controllers", ""],
        2,
        "an empty controller name",
    ),
    case(
        "sweep-scheduler-empty",
        [*shlex.split(SW), "--samples", "2", "--scheduler", ""],
        2,
        "address",
    ),
    case("sweep-no-starts", SW, 1, "--samples N"),
    case("sweep-too-many-runs", SW + "--samples 100000 --seeds 100", 1, "more than 1,000,000"),
    case("sweep-config-missing", SW + "--samples 2 --config none.toml", 1, "not found"),
    case(
        "sweep-config-nan",
        SW + "--samples 2 --config bad.toml",
        1,
        "rate_hz",
        bad_config("rate_nan"),
    ),
    case(
        "sweep-config-not-table",
        SW + "--samples 2 --config bad.toml",
        1,
        "loop",
        bad_config("not_table"),
    ),
    case(
        "sweep-out-file",
        SW.replace("--out out", "--out config.toml") + "--samples 2",
        1,
        "not a folder",
    ),
    case(
        "sweep-out-not-empty",
        SW.replace("--out out", "--out keep") + "--samples 2",
        1,
        "--overwrite",
    ),
    case(
        "sweep-scheduler-unreachable",
        SW + "--samples 2 --scheduler tcp://127.0.0.1:1",
        1,
        "cannot reach",
    ),
]

# -- capture-target --------------------------------------------------------------------------

CT = "capture-target --skip 0 "
CAPTURE = [
    case(
        "capture-camera-missing",
        CT + "--camera none.mp4 --out t.png",
        1,
        "no such file or folder: 'none.mp4'",
    ),
    case(
        "capture-camera-empty-file",
        CT + "--camera empty.mp4 --out t.png",
        1,
        "the camera file 'empty.mp4' is empty",
        lambda ws: write(ws / "empty.mp4", b""),
    ),
    case(
        "capture-min-features-unreachable",
        CT + "--camera none.mp4 --out t.png --min-features 100000",
        2,
        "--min-features 100000 is more than the 2000 features an image keeps: give at most 2000",
    ),
    case(
        "capture-camera-no-device",
        CT + "--camera 7 --out t.png",
        1,
        "cannot open the camera '7': check the device index",
    ),
    case(
        "capture-camera-fifo",
        CT + "--camera cam.fifo --out t.png",
        1,
        "did not open within",
        fifo("cam.fifo"),
    ),
    case(
        "capture-camera-empty",
        [*shlex.split(CT), "--camera", "", "--out", "t.png"],
        1,
        "names no camera",
    ),
    case(
        "capture-camera-damaged-photo",
        CT + "--camera photo.png --out t.png",
        1,
        "no frame could be decoded from 'photo.png'",
        lambda ws: write(ws / "photo.png", b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8),
    ),
    case(
        "capture-camera-empty-folder",
        CT + "--camera empty --out t.png",
        1,
        "no images",
        folder("empty"),
    ),
    case(
        "capture-camera-blank",
        CT + "--camera blank --out t.png",
        1,
        "refusing this target",
        both(folder("blank"), lambda ws: noise_png(ws / "blank" / "f.png", value=120)),
    ),
    case(
        "capture-out-in-camera-folder",
        CT + "--camera frames --out frames/t.png",
        1,
        "inside the folder",
    ),
    case(
        "capture-out-is-camera-file",
        CT + "--camera frames/frame_000000.png --out frames/frame_000000.png",
        1,
        "input",
    ),
    case("capture-out-extension", CT + "--camera frames --out t.gif2", 1, "not supported"),
    case("capture-out-folder", CT + "--camera frames --out keep", 1, "is a folder"),
    case(
        "capture-out-folder-png",
        CT + "--camera frames --out k.png",
        1,
        "is a folder",
        folder("k.png"),
    ),
    case(
        "capture-out-empty-path", [*shlex.split(CT), "--camera", "frames", "--out", ""], 2, "empty"
    ),
    case("capture-out-proc", CT + "--camera frames --out /proc/t.png", 1, "not writable"),
    case(
        "capture-min-features-0", CT + "--camera frames --out t.png --min-features 0", 2, "positive"
    ),
    case(
        "capture-min-features-huge",
        CT + "--camera frames --out t.png --min-features 1000000000",
        2,
        "at most",
    ),
    case(
        "capture-skip-negative",
        "capture-target --camera frames --out t.png --skip -1",
        2,
        "zero or more",
    ),
    case(
        "capture-skip-huge",
        "capture-target --camera frames --out t.png --skip 1000000",
        2,
        "at most 1,000",
    ),
]

# -- replay ----------------------------------------------------------------------------------

RP_TAIL = "--target target.png --calibration camera.yaml --out out"
RP = f"replay frames {RP_TAIL} "
STAMPS = "file,t_s\nframe_000000.png,0.0\n"
REPLAY = [
    case("replay-frames-missing", f"replay none {RP_TAIL}", 1, "frame folder not found"),
    case("replay-frames-empty", f"replay empty {RP_TAIL}", 1, "no images", folder("empty")),
    case("replay-frames-empty-path", ["replay", "", *shlex.split(RP_TAIL)], 2, "empty"),
    case(
        "replay-stamps-columns", RP, 1, "file,t_s", frames_with("name,time\nframe_000000.png,0\n")
    ),
    case("replay-stamps-nan", RP, 1, "not finite", frames_with(STAMPS.replace("0.0", "nan"))),
    case("replay-stamps-inf", RP, 1, "not finite", frames_with(STAMPS.replace("0.0", "inf"))),
    case("replay-stamps-text", RP, 1, "not a number", frames_with(STAMPS.replace("0.0", "soon"))),
    case(
        "replay-stamps-missing-frame",
        RP,
        1,
        "frame_000009.png is missing",
        frames_with(STAMPS + "frame_000009.png,0.1\n"),
    ),
    case(
        "replay-stamps-escape",
        RP,
        1,
        "not a file name inside",
        frames_with(STAMPS + "../target.png,0.1\n"),
    ),
    case(
        "replay-stamps-absolute",
        RP,
        1,
        "not a file name inside",
        frames_with(STAMPS + "/etc/hostname,0.1\n"),
    ),
    case(
        "replay-stamps-empty-name", RP, 1, "not a file name inside", frames_with(STAMPS + ",0.1\n")
    ),
    case(
        "replay-stamps-binary",
        RP,
        1,
        "not a readable CSV",
        lambda ws: write(ws / "frames" / "timestamps.csv", b"file,t_s\n\xff\xfe,0\n"),
    ),
    case(
        "replay-frame-corrupt",
        RP,
        1,
        "frame_000000.png is unreadable",
        lambda ws: write(ws / "frames" / "frame_000000.png", b"not a png at all"),
    ),
    case(
        "replay-frame-empty",
        RP,
        1,
        "frame_000001.png is not a file or empty",
        lambda ws: write(ws / "frames" / "frame_000001.png", b""),
    ),
    case(
        "replay-out-in-frames",
        "replay frames --target target.png --calibration camera.yaml --out frames/out",
        1,
        "inside the folder",
    ),
    case(
        "replay-out-is-frames",
        "replay frames --target target.png --calibration camera.yaml --out frames --overwrite",
        1,
        "inside the folder",
    ),
    case("replay-out-file", RP + "--out config.toml", 1, "not a folder"),
    case("replay-out-not-empty", RP + "--out keep", 1, "--overwrite"),
    case(
        "replay-out-holds-target",
        "replay frames --target run/t.png --calibration camera.yaml --out run --overwrite",
        1,
        "holds the input",
        copy("target.png", "run/t.png"),
    ),
    case("replay-out-empty-path", [*shlex.split(RP), "--out", ""], 2, "empty"),
    case(
        "replay-target-missing",
        "replay frames --target none.png --calibration camera.yaml --out out",
        1,
        "image not found",
    ),
    case(
        "replay-target-not-image",
        "replay frames --target config.toml --calibration camera.yaml --out out",
        1,
        "not an image",
    ),
    case(
        "replay-target-blank",
        "replay frames --target blank.png --calibration camera.yaml --out out",
        1,
        "too little texture",
        lambda ws: noise_png(ws / "blank.png", value=128),
    ),
    case(
        "replay-target-empty-path",
        ["replay", "frames", "--target", "", "--calibration", "camera.yaml"],
        2,
        "empty",
    ),
    case(
        "replay-calibration-missing",
        "replay frames --target target.png --calibration none.yaml --out out",
        1,
        "not found",
    ),
    case(
        "replay-calibration-bomb",
        "replay frames --target target.png --calibration bad.yaml --out out",
        1,
        "aliases",
        bad_calibration("alias_bomb"),
    ),
    case(
        "replay-calibration-ragged",
        "replay frames --target target.png --calibration bad.yaml --out out",
        1,
        "numbers only",
        bad_calibration("ragged"),
    ),
    case(
        "replay-calibration-other-size",
        "replay frames --target small.png --calibration camera.yaml --out out",
        1,
        "640x480",
        lambda ws: noise_png(ws / "small.png", (240, 320)),
    ),
    case("replay-config-nan", RP + "--config bad.toml", 1, "rate_hz", bad_config("rate_nan")),
    case("replay-config-k-v-inf", RP + "--config bad.toml", 1, "k_v", bad_config("k_v_inf")),
    case("replay-rate-nan", RP + "--rate nan", 2, "finite"),
    case("replay-rate-0", RP + "--rate 0", 2, "positive"),
    case("replay-duration-inf", RP + "--duration inf", 2, "finite"),
    case("replay-controller", RP + "--controller pid", 2, "invalid choice"),
]

# -- bench, config, plot ---------------------------------------------------------------------

BENCH = [
    case(f"bench-{flag}-{value}", f"bench --{flag} {value}", 2, match)
    for flag, value, match in [
        ("frames", "0", "positive"),
        ("frames", "1000000000", "at most 1,000"),
        ("frames", "nan", "whole number"),
        ("threads", "0", "positive"),
        ("threads", "100000", "at most"),
    ]
]

CONFIG = [
    case("config-missing", "config --config none.toml", 1, "not found"),
    case("config-nan", "config --config bad.toml", 1, "rate_hz", bad_config("rate_nan")),
    case("config-overflow", "config --config bad.toml", 1, "rate_hz", bad_config("float_overflow")),
    case("config-empty-path", ["config", "--config", ""], 2, "empty"),
    case("config-folder", "config --config keep", 1, "folder"),
    case("config-deep", "config --config bad.toml", 1, "nest", bad_config("deep_arrays")),
]

LOG_HEADER = "step,t_s,x_m\n"
PLOT = [
    case("plot-missing", "plot none", 1, "does not exist"),
    case("plot-no-log", "plot keep", 1, "no log.csv"),
    case("plot-empty-path", ["plot", ""], 2, "empty"),
    case(
        "plot-log-empty",
        "plot bad",
        1,
        "header",
        lambda ws: write(ws / "bad" / "log.csv", ""),
    ),
    case(
        "plot-log-text",
        "plot bad",
        1,
        "header",
        lambda ws: write(ws / "bad" / "log.csv", "hello\nworld\n"),
    ),
    case(
        "plot-log-header-only",
        "plot bad",
        1,
        "no steps",
        lambda ws: write(ws / "bad" / "log.csv", LOG_HEADER),
    ),
    case(
        "plot-log-all-garbage",
        "plot bad",
        1,
        "3 damaged rows",
        lambda ws: write(ws / "bad" / "log.csv", LOG_HEADER + "a,b,c\n0,x,1\n1,2\n"),
    ),
    case(
        "plot-log-binary",
        "plot bad",
        1,
        "damaged",
        lambda ws: write(ws / "bad" / "log.csv", LOG_HEADER.encode() + b"\x00\x00\x00\n"),
    ),
    case("plot-log-folder", "plot bad", 1, "no log.csv", folder("bad/log.csv")),
    case(
        "plot-config-bad",
        "plot run",
        1,
        "rate_hz",
        lambda ws: write(ws / "run" / "config.toml", "[loop]\nrate_hz = nan\n"),
    ),
    case("plot-figure-is-folder", "plot run", 1, "is a folder", folder("run/outputs.png")),
]

# -- run (the input side; the robot is a dry run, the camera the recorded frames) ------------

RUN = "run --camera frames --robot dry-run --target target.png --calibration camera.yaml "
RUN_CASES = [
    case(
        "run-target-missing",
        RUN.replace("target.png", "none.png") + "--out out",
        1,
        "image not found",
    ),
    case(
        "run-target-empty-path",
        [*shlex.split(RUN.replace("target.png", "''")), "--out", "out"],
        2,
        "empty",
    ),
    case(
        "run-calibration-bomb",
        RUN.replace("camera.yaml", "bad.yaml") + "--out out",
        1,
        "aliases",
        bad_calibration("alias_bomb"),
    ),
    case(
        "run-calibration-strings",
        RUN.replace("camera.yaml", "bad.yaml") + "--out out",
        1,
        "numbers only",
        bad_calibration("strings"),
    ),
    case(
        "run-config-inf",
        RUN + "--out out --config bad.toml",
        1,
        "max_steps_per_s",
        bad_config("max_steps_inf"),
    ),
    case("run-config-missing", RUN + "--out out --config none.toml", 1, "not found"),
    case("run-out-file", RUN + "--out config.toml", 1, "not a folder"),
    case("run-out-not-empty", RUN + "--out keep", 1, "--overwrite"),
    case("run-out-in-camera-folder", RUN + "--out frames/run", 1, "inside the folder"),
    case(
        "run-out-holds-calibration",
        RUN.replace("camera.yaml", "run/cam.yaml") + "--out run --overwrite",
        1,
        "holds the input",
        copy("camera.yaml", "run/cam.yaml"),
    ),
    case(
        "run-record-in-camera-folder", RUN + "--out out --record frames/rec", 1, "inside the folder"
    ),
    case("run-record-is-camera-folder", RUN + "--out out --record frames", 1, "inside the folder"),
    case("run-record-not-empty", RUN + "--out out --record keep", 1, "not empty"),
    case("run-record-file", RUN + "--out out --record config.toml", 1, "not a folder"),
    case("run-rate-nan", RUN + "--out out --rate nan", 2, "finite"),
    case("run-duration-huge", RUN + "--out out --duration 1e9", 2, "at most"),
    case("run-out-empty-path", [*shlex.split(RUN), "--out", ""], 2, "empty"),
]

# -- outputs that collide or exist, values of the wrong type (a new user's trial) -------------


def existing(name: str) -> Callable[[Path], Path]:
    return lambda ws: write(ws / name, b"a file the user owns")


LATER = [
    # a fresh trial of session 7: a teaching drive slow enough to run for years
    case(
        "teach-speed-tiny",
        "teach --fidelity points --no-figures --speed 1e-9 --out out",
        2,
        "--speed: must be at least 0.005",
    ),
    # left from the last release's own trial (issue 22): abbreviations, conflicts, no speed
    case("simulate-abbreviated-option", SIM + "--dur 3", 2, "unrecognized arguments: --dur"),
    case("sweep-samples-and-grid", SW + "--samples 3 --grid 2,2,2", 2, "not allowed with"),
    case("drive-without-a-speed", "drive --robot dry-run", 2, "give a speed"),
    case(
        "simulate-rerun-is-out",
        SIM.replace("--out out", "--out r.rrd") + "--rerun r.rrd",
        1,
        "is also the --out output",
    ),
    case(
        "simulate-video-is-out",
        SIM.replace("--out out", "--out v.mp4") + "--video v.mp4",
        1,
        "is also the --out output",
    ),
    case("simulate-video-exists", SIM + "--video old.mp4", 1, "--overwrite", existing("old.mp4")),
    case("simulate-video-in-bag", SIM + "--bag b --video b/v.mp4", 1, "inside the --bag folder"),
    case(
        "simulate-rerun-in-missing-subfolder",
        SIM + "--rerun out/sub/r.rrd",
        1,
        "does not exist and the run makes only",
    ),
    case("run-record-is-bag", RUN + "--out o --record r --bag r", 1, "is also the --record"),
    case(
        "run-rerun-in-record",
        RUN + "--out o --record r --rerun r/x.rrd",
        1,
        "inside the --record folder",
    ),
    case("estimate-draw-exists", EST + "--draw m.png", 1, "--overwrite", existing("m.png")),
    case("calibrate-out-exists", CAL + "--out c.yaml", 1, "--overwrite", existing("c.yaml")),
    case(
        "capture-out-exists",
        CT + "--camera current.png --out t.png",
        1,
        "--overwrite",
        existing("t.png"),
    ),
    case("sweep-scheduler-no-port", SW + "--samples 2 --scheduler nonsense", 1, "tcp://host"),
    case(
        "simulate-config-bool-rate",
        SIM + "--config b.toml",
        1,
        "loop.rate_hz: must be a number",
        lambda ws: write(ws / "b.toml", "[loop]\nrate_hz = true\n"),
    ),
    case(
        "simulate-config-text-rate",
        SIM + "--config b.toml",
        1,
        "loop.rate_hz: must be a number",
        lambda ws: write(ws / "b.toml", '[loop]\nrate_hz = "10"\n'),
    ),
    case(
        "simulate-config-text-switch",
        SIM + "--config b.toml",
        1,
        "controller.search.enabled: must be true or false",
        lambda ws: write(ws / "b.toml", '[controller.search]\nenabled = "no"\n'),
    ),
    case(
        "simulate-config-number-switch",
        SIM + "--config b.toml",
        1,
        "scene.rig: must be true",
        lambda ws: write(ws / "b.toml", "[scene]\nrig = 1\n"),
    ),
]

# -- names no writer takes, hosts no resolver takes (issue 22, point 4) ------------------------

NOT_UTF8 = os.fsdecode(b"rec\xff")
SIM_IMAGE = SIM.replace("--fidelity model", "--fidelity image")
LONG = "n" * 300


def symlink_loop(ws: Path) -> None:
    os.symlink("loop_b", ws / "loop_a")
    os.symlink("loop_a", ws / "loop_b")


NAMES = [
    case(
        "simulate-record-not-utf8",
        [*shlex.split(SIM_IMAGE), "--record", NOT_UTF8],
        1,
        "not valid UTF-8",
    ),
    case("simulate-rerun-not-utf8", [*shlex.split(SIM), "--rerun", NOT_UTF8 + ".rrd"], 1, "UTF-8"),
    case("simulate-out-name-too-long", SIM.replace("--out out", f"--out {LONG}"), 1, "300 bytes"),
    case(
        "simulate-out-name-too-long-deep",
        SIM.replace("--out out", f"--out sub/{LONG}/x"),
        1,
        "300 bytes",
    ),
    case("simulate-video-name-too-long", SIM + f"--video {LONG}.mp4", 1, "bytes long"),
    case(
        "simulate-out-in-symlink-loop",
        SIM.replace("--out out", "--out loop_a/x"),
        1,
        "symbolic-link loop",
        symlink_loop,
    ),
    case(
        "simulate-record-in-symlink-loop",
        SIM_IMAGE + "--record loop_a",
        1,
        "symbolic-link loop",
        symlink_loop,
    ),
    case(
        "simulate-overwrite-log-is-a-folder",
        SIM + "--overwrite",
        1,
        "holds log.csv, which is not a file",
        folder("out/log.csv"),
    ),
    case(
        "simulate-overwrite-config-is-a-folder",
        SIM + "--overwrite",
        1,
        "holds config.toml, which is not a file",
        folder("out/config.toml"),
    ),
    case(
        "replay-bag-fifo-mcap", f"replay f.mcap {RP_TAIL}", 1, "not a regular file", fifo("f.mcap")
    ),
    case("replay-bag-fifo-db3", f"replay f.db3 {RP_TAIL}", 1, "not a regular file", fifo("f.db3")),
    case(
        "replay-bag-folder-with-fifo",
        f"replay b {RP_TAIL}",
        1,
        "metadata.yaml is not a regular file",
        both(folder("b"), fifo("b/metadata.yaml")),
    ),
    case("drive-epuck2-host-too-long", f"drive --robot epuck2:{LONG} --v 0", 1, "at most 253"),
    case("drive-epuck2-label-too-long", f"drive --robot epuck2:a.{'b' * 64}.c --v 0", 1, "63"),
]

ALL: list[Case] = [
    *SIMULATE,
    *ESTIMATE,
    *CALIBRATE,
    *SWEEP,
    *CAPTURE,
    *REPLAY,
    *BENCH,
    *CONFIG,
    *PLOT,
    *RUN_CASES,
    *LATER,
    *NAMES,
]
