"""Settings of the vision front end (one validated model, shared by its stages)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from hbvs.core.params import Params
from hbvs.vision.epipolar import FundamentalParams
from hbvs.vision.features import FeatureParams
from hbvs.vision.homography import HomographyParams
from hbvs.vision.rig import RigParams

EpipoleSource = Literal["homography", "fundamental", "rig"]


class TrackingParams(Params):
    """Frame-to-frame tracking and when to re-anchor on the target."""

    reanchor_every: int = Field(
        15, ge=1, le=10_000, description="check against the target at least every N frames"
    )
    min_kept_ratio: float = Field(
        0.5, gt=0, le=1, description="check against the target when fewer points survive"
    )
    min_inlier_ratio: float = Field(
        0.7, gt=0, le=1, description="check against the target below this inlier share"
    )
    max_rms_px: float = Field(
        1.5, gt=0, le=100, description="check against the target above this residual"
    )
    window_px: int = Field(15, ge=5, le=51, description="Lucas-Kanade window")
    levels: int = Field(2, ge=0, le=6, description="pyramid levels")
    fb_max_px: float = Field(0.7, gt=0, le=100, description="largest forward-backward error kept")
    backward_check: bool = Field(False, description="also track back, keep tracks within fb_max_px")
    max_residual_px: float = Field(
        0.7, gt=0, le=100, description="drop tracks farther from the fitted homography"
    )


class EstimatorParams(Params):
    """Everything the vision front end needs besides the images and the camera."""

    frontend: Literal["features", "tracking"] = Field(
        "tracking", description="track between anchor frames, or match features every frame"
    )
    features: FeatureParams = FeatureParams()
    tracking: TrackingParams = TrackingParams()
    homography: HomographyParams = HomographyParams()
    epipoles: EpipoleSource = Field("homography", description="where the epipoles come from")
    fundamental: FundamentalParams = FundamentalParams()
    rig: RigParams = RigParams()
    wall_tilt_deg: float = Field(0.0, gt=-80, lt=80, description="prior on the wall's turn")
    estimate_normal: bool = Field(True, description="learn the wall's normal from the frames")
    refine_passes: int = Field(
        2, ge=0, le=3, description="rectify-and-track passes that remove perspective bias"
    )
    mask: list[tuple[int, int, int, int]] = Field(
        default_factory=list, max_length=256, description="target regions (x, y, w, h) to leave out"
    )
