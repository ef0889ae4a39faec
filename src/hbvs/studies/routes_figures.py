"""The route study's figures: for each shape, the taught path with the repeated ones from
above, and the cross-track error along the route (:func:`~hbvs.sim.route_figures.route_figure`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config.route import ArenaConfig
from hbvs.sim.route_figures import STYLES, logged_path, route_figure


def route_figures(
    out: Path, rows: Sequence[dict[str, Any]], arena: ArenaConfig, seed: int = 0
) -> list[Path]:
    """``route_SHAPE.png`` for each shape in ``rows`` (the repeats of seed ``seed``)."""
    import matplotlib.pyplot as plt

    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    written = []
    for shape in sorted({r["shape"] for r in rows}):
        doc = json.loads((out / "routes" / f"{shape}-s{seed}" / "route.json").read_text())
        taught = np.column_stack([doc["path_truth"]["x_m"], doc["path_truth"]["z_m"]])
        keys = np.array([[k["truth"]["x_m"], k["truth"]["z_m"]] for k in doc["keys"]])
        faults = sorted({r["fault"] for r in rows if r["shape"] == shape})
        runs = []
        for r in rows:
            if r["shape"] != shape or r["seed"] != seed:
                continue
            name = f"{shape}-s{seed}-{r['fault']}-{r['method']}"
            xz = logged_path(out / "repeats" / name / "log.csv")
            if xz is not None:
                colour = colours[faults.index(r["fault"]) % len(colours)]
                style = STYLES.get(r["method"], "-")
                runs.append((f"{r['fault']}, {r['method']}", xz, style, colour))
        title = f"{shape}: taught and repeated (seed {seed})"
        written.append(route_figure(out / f"route_{shape}.png", arena, taught, keys, runs, title))
    return written
