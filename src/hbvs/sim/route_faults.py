"""The faults a route meets between teaching and repeating (``hbvs repeat --fault``, the route
study): lighting (exposure and tone curve +-50%; a lamp 0.2 m above the walls toward the front-
right corner that lights the arena unevenly, walls 0.6x to 2.5x as bright), an occluder over
half the image for 4 s, a kidnap mid-route (0.3 m to the robot's right, turned 45 degrees),
odometry that under-reads the motion by 10% and drifts 6 deg per metre rolled, one and three
consecutive keys deleted, a start 0.2 m off the route.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

#: Faults between teaching and repeating: config overrides, start offset (m, m, deg), keys
#: deleted from the middle of the route.
ROUTE_FAULTS: dict[str, tuple[dict[str, Any], tuple[float, float, float], int]] = {
    "none": ({}, (0.0, 0.0, 0.0), 0),
    "brighter": ({"sensor": {"gain": 1.5, "gamma": 0.67}}, (0.0, 0.0, 0.0), 0),
    "darker": ({"sensor": {"gain": 0.5, "gamma": 1.5}}, (0.0, 0.0, 0.0), 0),
    "lamp": (
        {"route": {"arena": {"light_m": [0.3, -0.6, 0.2], "light_share": 0.5}}},
        (0.0, 0.0, 0.0),
        0,
    ),
    "occluder": (
        {
            "faults": {
                "occluder": [0.25, 0.0, 0.5, 1.0],
                "occluder_from_s": 6.0,
                "occluder_until_s": 10.0,
            }
        },
        (0.0, 0.0, 0.0),
        0,
    ),
    "kidnap": (
        {
            "faults": {
                "kidnap_at_s": 8.0,
                "kidnap_move_m": [0.3, 0.0],
                "kidnap_turn_deg": 45.0,
                "kidnap_frame": "robot",
            }
        },
        (0.0, 0.0, 0.0),
        0,
    ),
    "odometry": (
        {"faults": {"wheel_scale_error": 0.1, "heading_drift_deg_m": 6.0}},
        (0.0, 0.0, 0.0),
        0,
    ),
    "missing1": ({}, (0.0, 0.0, 0.0), 1),
    "missing3": ({}, (0.0, 0.0, 0.0), 3),
    "start_off": ({}, (0.2, 0.0, 0.0), 0),
}


def without_keys(route: Path, copy: Path, n: int) -> Path:
    """A copy of a route with ``n`` consecutive keys deleted from its middle."""
    shutil.copytree(route, copy, dirs_exist_ok=True)
    doc = json.loads((copy / "route.json").read_text(encoding="utf-8"))
    keys = doc["keys"]
    first = max(1, len(keys) // 2 - n // 2)
    doc["keys"] = keys[:first] + keys[first + n :]
    doc["deleted_keys"] = [k["index"] for k in keys[first : first + n]]
    (copy / "route.json").write_text(json.dumps(doc), encoding="utf-8")
    return copy
