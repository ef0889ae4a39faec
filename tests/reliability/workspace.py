"""A folder of valid inputs every bad-input case starts from, and the checks each case makes.

The template is built once per session (rendered images, a calibration, a recording, a finished
run folder, chessboard views from ``tests/data``); each case gets its own copy, runs in it (so
that default output folders would land in it), and is checked by hashing every file before and
after: inputs byte-identical, nothing new (no summary, no half-made run folder, no image).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose

from ..scenes import CAMERA, image
from ..support import DATA

#: The chessboard views copied into the workspace (three distinct ones).
VIEWS = ("left01.jpg", "left02.jpg", "left03.jpg")
#: A short valid configuration (model fidelity).
CONFIG = '[loop]\nrate_hz = 5.0\nduration_s = 2.0\n[controller]\nname = "fov_homing"\n'


def build_template(root: Path) -> Path:
    """Write the valid inputs into ``root`` and return it."""
    root.mkdir(parents=True, exist_ok=True)
    target = image("wall", Pose(0.0, 0.0, 0.0))
    cv2.imwrite(str(root / "target.png"), target)
    cv2.imwrite(str(root / "current.png"), image("wall", Pose.from_degrees(0.12, -0.40, 20)))
    save_camera(CAMERA, root / "camera.yaml")
    (root / "config.toml").write_text(CONFIG, encoding="utf-8")
    views = root / "views"
    views.mkdir()
    for name in VIEWS:
        shutil.copyfile(DATA / "chessboard_left" / name, views / name)
    frames = root / "frames"
    frames.mkdir()
    rows = ["file,t_s"]
    for k, s in enumerate((0.0, 0.5, 1.0)):
        name = f"frame_{k:06d}.png"
        pose = Pose.from_degrees(0.12 * (1 - s), -0.40 * (1 - s), 20 * (1 - s))
        cv2.imwrite(str(frames / name), image("wall", pose))
        rows.append(f"{name},{0.1 * k:.6f}")
    (frames / "timestamps.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    keep = root / "keep"
    keep.mkdir()
    (keep / "notes.txt").write_text("a folder that holds something\n", encoding="utf-8")
    _finished_run(root / "run")
    return root


def _finished_run(folder: Path) -> None:
    from hbvs.config import resolve_config
    from hbvs.sim.run import simulate

    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"rate_hz": 5, "duration_s": 2}})
    simulate(cfg, folder, figures=False)


def snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root``: files by content hash, folders, links and pipes by kind."""
    out: dict[str, str] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            mode = p.lstat().st_mode
            if stat.S_ISLNK(mode):
                out[rel] = "link:" + os.readlink(p)
            elif stat.S_ISDIR(mode):
                out[rel] = "dir"
            elif stat.S_ISREG(mode):
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
            else:
                out[rel] = "special"
    return out


def changes(before: dict[str, str], after: dict[str, str]) -> list[str]:
    """What differs between two snapshots, one entry a line."""
    out = [f"new: {k}" for k in sorted(set(after) - set(before))]
    out += [f"gone: {k}" for k in sorted(set(before) - set(after))]
    out += [f"changed: {k}" for k in sorted(before.keys() & after.keys()) if before[k] != after[k]]
    return out


def one_line(err: str) -> str:
    """The only line on stderr (asserting there is exactly one and no traceback)."""
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


def write(path: Path, data: str | bytes) -> Path:
    """Write text or bytes to ``path`` (folders made) and return it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    return path


def noise_png(path: Path, size: tuple[int, int] = (480, 640), value: int | None = None) -> Path:
    """A PNG of uniform grey (``value``) or of seeded noise."""
    if value is None:
        img = np.random.default_rng(0).integers(0, 255, size, dtype=np.uint8)
    else:
        img = np.full(size, value, np.uint8)
    cv2.imwrite(str(path), img)
    return path
