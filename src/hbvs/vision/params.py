"""Settings of the vision front end (one validated model, shared by its stages)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from hbvs.vision.epipolar import FundamentalParams
from hbvs.vision.features import FeatureParams
from hbvs.vision.homography import HomographyParams
from hbvs.vision.rig import RigParams

EpipoleSource = Literal["homography", "fundamental", "rig"]


class EstimatorParams(BaseModel):
    """Everything the vision front end needs besides the images and the camera."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    features: FeatureParams = FeatureParams()
    homography: HomographyParams = HomographyParams()
    epipoles: EpipoleSource = Field("homography", description="where the epipoles come from")
    fundamental: FundamentalParams = FundamentalParams()
    rig: RigParams = RigParams()
    wall_tilt_deg: float = Field(0.0, gt=-80, lt=80, description="prior on the wall's turn")
    estimate_normal: bool = Field(True, description="learn the wall's normal from the frames")
    refine_passes: int = Field(
        1, ge=0, le=3, description="rectify-and-track passes that remove perspective bias"
    )
    mask: list[tuple[int, int, int, int]] = Field(
        default_factory=list, description="target regions (x, y, w, h) to leave out"
    )
