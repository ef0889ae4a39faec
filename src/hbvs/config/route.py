"""Teach and repeat (``[route]``): the arena routes are taught in, when a key image is taken,
how a route is followed.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from hbvs.core.params import Params


class ArenaConfig(Params):
    """The simulated world of routes: a walled rectangle, each wall its own texture.

    Arena frame (metres; y down, as every frame here): walls at ``x = +-half_width_m``,
    ``z = front_m`` and ``z = -back_m``, all ``height_m`` tall and centred on the camera's
    height, the floor at their lower edge.
    """

    half_width_m: float = Field(1.0, gt=0.2, le=50, description="side walls at x = +-this")
    front_m: float = Field(1.0, gt=0.2, le=50, description="front wall at z = this")
    back_m: float = Field(1.2, gt=0.2, le=50, description="back wall at z = -this")
    height_m: float = Field(0.8, gt=0.05, le=20, description="height of the walls")
    texture: Literal["newspaper", "photo"] = Field("newspaper", description="walls' texture")
    texture_px_per_m: float = Field(
        700.0, gt=50, le=5000, description="scale of the generated wall textures"
    )
    texture_seed: int = Field(
        21, ge=0, le=2**32 - 1, description="first seed of the textures (one per surface)"
    )
    points_per_m2: float = Field(
        400.0, gt=1, le=100_000, description="points fidelity: wall points per square metre"
    )
    posters_per_wall: int = Field(
        0, ge=0, le=8, description="posters pasted on each wall, at seeded places (image fidelity)"
    )
    poster_width_m: float = Field(
        0.3, gt=0.02, le=10, description="a poster's width (its height: the image's aspect)"
    )
    poster_image: str = Field(
        "generated",
        min_length=1,
        description="'generated' (a photo-like picture each, 3:4) or an image file (every poster)",
    )
    light_m: tuple[float, float, float] | None = Field(
        None,
        description="a lamp at (x, y, z), m, arena frame (y down): the surfaces are lit by it, "
        "unevenly, instead of evenly (image fidelity)",
    )
    light_share: float = Field(
        0.6, ge=0, le=1, description="share of the light that comes from the lamp (the rest even)"
    )


class KeyRule(Params):
    """When teaching takes a new key image (whichever comes first)."""

    min_overlap: float = Field(
        0.6, gt=0, lt=1, description="the last key covers less of the view than this"
    )
    min_inlier_fraction: float = Field(
        0.4, ge=0, lt=1, description="fewer of the matches to the last key are inliers"
    )
    max_distance_m: float = Field(0.15, gt=0.01, le=100, description="driven since the last key")
    max_turn_deg: float = Field(25.0, gt=1, le=180, description="turned since the last key")


class FollowParams(Params):
    """How a route is repeated: steering on the taught path, switching keys, homing at the end."""

    speed_m_s: float = Field(0.05, gt=0, le=10, description="forward speed along the route")
    lookahead_m: float = Field(
        0.1, gt=0.01, le=10, description="approach distance: off the path by this, head 45 deg in"
    )
    heading_gain: float = Field(
        2.0, gt=0, le=100, description="turn rate per radian of heading error, 1/s"
    )
    max_turn_rate_rad_s: float = Field(1.5, gt=0, le=100, description="largest |w| when driving")
    turn_on_spot_deg: float = Field(
        60.0, gt=0, le=180, description="turn on the spot first when heading further off"
    )
    switch_margin_m: float = Field(
        0.02, ge=0, le=1, description="hysteresis: a key is passed this far beyond it"
    )
    search_window_m: float = Field(
        0.3, gt=0.01, le=100, description="how far along the route a step may move its place"
    )
    homing_distance_m: float = Field(
        0.12, gt=0, le=10, description="hand over to the homing controller this far from the end"
    )
    home_frontend: Literal["features", "tracking"] = Field(
        "features",
        description="the homing registers the last key by features matched in every frame "
        "(precise where it sees several surfaces; SIFT's time a frame) or by tracked corners",
    )
    gate_m: float = Field(
        0.015, gt=0, le=10, description="a registration this far from the odometry's is refused"
    )
    gate_deg: float = Field(4.0, gt=0, le=180, description="... or turned this far from it")
    gate_per_m: float = Field(
        0.2, ge=0, le=10, description="the gate widens by this (m, rad) per metre driven blind"
    )
    min_inliers: int = Field(
        20, ge=4, le=100_000, description="fewer inliers: follow odometry, slowed down"
    )
    slow_factor: float = Field(0.5, gt=0, le=1, description="speed factor on odometry alone")
    lost_after_s: float = Field(
        3.0, gt=0, le=600, description="on odometry alone this long: stop and localise anew"
    )
    search_turn_rate_rad_s: float = Field(
        0.4, gt=0, le=10, description="turn rate while looking for the route (one turn at most)"
    )


class RouteConfig(Params):
    """Teach and repeat: the shape taught in simulation, the arena, the key rule, following."""

    shape: Literal["straight", "l", "s", "loop", "eight"] = Field(
        "l", description="the shipped shape hbvs teach drives in simulation"
    )
    teach_speed_m_s: float = Field(
        # at least 5 mm/s: a slower drive's time limit (twice the route's length over the speed)
        # would run for days of simulated time (1e-9 m/s: 60 years)
        0.05,
        ge=0.005,
        le=10,
        description="speed of the simulated teaching drive (and of keyboard teaching)",
    )
    arena: ArenaConfig = ArenaConfig()
    keys: KeyRule = KeyRule()
    follow: FollowParams = FollowParams()
