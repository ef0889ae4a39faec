"""The route study's figures: for each shape, the taught path with the repeated ones from
above, and the cross-track error along the route.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.record.runlog import read_log
from hbvs.route.geometry import track

#: Line styles: hbvs solid, the baselines dashed and dotted.
STYLES = {"hbvs": "-", "odometry": "--", "heading": ":"}


def _xz(log_path: Path) -> np.ndarray | None:
    if not log_path.is_file():
        return None
    log = read_log(log_path)
    try:
        return np.array([[float(x), float(z)] for x, z in zip(log["x_m"], log["z_m"], strict=True)])
    except (KeyError, ValueError):
        return None


def route_figures(out: Path, rows: Sequence[dict[str, Any]], seed: int = 0) -> list[Path]:
    """``route_SHAPE.png`` for each shape in ``rows`` (the repeats of seed ``seed``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for shape in sorted({r["shape"] for r in rows}):
        route_dir = out / "routes" / f"{shape}-s{seed}"
        doc = json.loads((route_dir / "route.json").read_text(encoding="utf-8"))
        taught = np.column_stack([doc["path_truth"]["x_m"], doc["path_truth"]["z_m"]])
        keys = np.array([[k["truth"]["x_m"], k["truth"]["z_m"]] for k in doc["keys"]])
        fig, (top, along) = plt.subplots(1, 2, figsize=(12, 5))
        top.plot(taught[:, 0], taught[:, 1], color="black", lw=3, alpha=0.3, label="taught")
        top.plot(keys[:, 0], keys[:, 1], "k.", ms=6, label="keys")
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        faults = sorted({r["fault"] for r in rows if r["shape"] == shape})
        for r in rows:
            if r["shape"] != shape or r["seed"] != seed:
                continue
            xz = _xz(out / "repeats" / f"{shape}-s{seed}-{r['fault']}-{r['method']}" / "log.csv")
            if xz is None or not len(xz):
                continue
            colour = colours[faults.index(r["fault"]) % len(colours)]
            label = f"{r['fault']}, {r['method']}"
            style = STYLES.get(r["method"], "-")
            top.plot(xz[:, 0], xz[:, 1], style, color=colour, lw=1, label=label)
            s, cross = track(taught, xz)
            along.plot(s, cross * 1000, style, color=colour, lw=1, label=label)
        top.set_aspect("equal")
        top.set_xlabel("x (m, arena frame)")
        top.set_ylabel("z (m)")
        top.set_title(f"{shape}: taught and repeated paths (seed {seed})")
        top.legend(fontsize=6, loc="best")
        along.set_xlabel("along the taught path (m)")
        along.set_ylabel("cross-track error (mm, + left)")
        along.axhline(0, color="black", lw=0.5)
        along.set_title("cross-track error along the route")
        fig.tight_layout()
        path = out / f"route_{shape}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
