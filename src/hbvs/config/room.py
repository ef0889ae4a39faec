"""The room around the target wall (``[scene.room]``): side walls, a back wall, a floor."""

from __future__ import annotations

from pydantic import Field, model_validator

from hbvs.core.params import Params

#: Texture kinds a room surface can have: a generated page, generated "photographs", or none.
ROOM_TEXTURES = ("newspaper", "photo", "plain")


class RoomConfig(Params):
    """A room around the target wall, so that a robot turned away sees something else.

    The target wall is the room's front; side walls stand at ``x = +-half_width_m``, the back
    wall at ``z = -back_m`` (target frame, metres), all as tall as the target wall and centred
    on the camera's height; the floor lies at the walls' lower edge. Each surface has its own
    generated texture (a different newspaper page by default), which is *not* the target.
    """

    enabled: bool = Field(False, description="build the room (the target wall alone if false)")
    half_width_m: float = Field(0.6, gt=0.05, le=20, description="side walls at x = +-this")
    back_m: float = Field(1.2, gt=0.05, le=50, description="back wall at z = -this")
    side_texture: str = Field("newspaper", description="newspaper, photo or plain")
    back_texture: str = Field("newspaper", description="newspaper, photo or plain")
    floor_texture: str = Field("photo", description="newspaper, photo or plain")
    texture_seed: int = Field(
        1, ge=0, le=2**32 - 1, description="first seed of the room's textures (one per surface)"
    )
    texture_px_per_m: float = Field(
        600.0, gt=50, le=5000, description="scale of the room's generated textures"
    )
    false_matches: int = Field(
        12,
        ge=0,
        le=10_000,
        description="points fidelity: spurious matches per frame from each other wall in view",
    )

    @model_validator(mode="after")
    def _known_textures(self) -> RoomConfig:
        for name in ("side_texture", "back_texture", "floor_texture"):
            if getattr(self, name) not in ROOM_TEXTURES:
                raise ValueError(f"{name} must be one of {', '.join(ROOM_TEXTURES)}")
        return self
