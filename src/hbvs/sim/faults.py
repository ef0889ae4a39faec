"""Camera faults for robustness studies.

Dropped frames, an occluder, an exposure jump, bursts of outlier matches. Each is off by
default and acts only inside its time window.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator


class FaultParams(BaseModel):
    """Which faults happen, and when (times in seconds of simulated time)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    drop_probability: float = Field(0.0, ge=0, le=1, description="chance that a frame is lost")
    occluder: tuple[float, float, float, float] | None = Field(
        None, description="(x, y, w, h) of the image covered, as fractions of its size"
    )
    occluder_from_s: float = Field(0.0, ge=0)
    occluder_until_s: float = Field(1e9, ge=0)
    exposure_jump_at_s: float | None = Field(None, ge=0, description="when the exposure jumps")
    exposure_gain: float = Field(1.8, gt=0, description="brightness factor after the jump")
    outlier_burst_from_s: float | None = Field(None, ge=0)
    outlier_burst_until_s: float = Field(0.0, ge=0)
    outlier_burst_fraction: float = Field(
        0.5, ge=0, lt=1, description="share of the matches that are wrong during a burst"
    )

    @model_validator(mode="after")
    def _check(self) -> FaultParams:
        if self.occluder is not None:
            x, y, w, h = self.occluder
            if not (0 <= x < 1 and 0 <= y < 1 and 0 < w <= 1 and 0 < h <= 1):
                raise ValueError("occluder must be (x, y, w, h) fractions within the image")
        return self

    def occluder_px(self, t: float, width: int, height: int) -> tuple[int, int, int, int] | None:
        """The occluded rectangle ``(x0, y0, x1, y1)`` in pixels at time ``t``, or ``None``."""
        if self.occluder is None or not self.occluder_from_s <= t < self.occluder_until_s:
            return None
        x, y, w, h = self.occluder
        return (
            int(x * width),
            int(y * height),
            int(min(1, x + w) * width),
            int(min(1, y + h) * height),
        )

    def gain(self, t: float) -> float:
        """Exposure factor at time ``t``."""
        if self.exposure_jump_at_s is not None and t >= self.exposure_jump_at_s:
            return self.exposure_gain
        return 1.0

    def burst(self, t: float) -> bool:
        """Whether an outlier burst is on at time ``t``."""
        start = self.outlier_burst_from_s
        return start is not None and start <= t < self.outlier_burst_until_s

    def dropped(self, rng: np.random.Generator) -> bool:
        """Draw whether this frame is lost."""
        return self.drop_probability > 0 and bool(rng.random() < self.drop_probability)


def scramble_tiles(
    image: np.ndarray, fraction: float, rng: np.random.Generator, tile: int = 32
) -> np.ndarray:
    """Swap a ``fraction`` of the image's tiles among themselves.

    The swapped tiles hold features that match the target at the wrong places: an outlier
    burst, as a repeated pattern or a reflection would make.
    """
    h, w = image.shape[:2]
    ny, nx = h // tile, w // tile
    n = ny * nx
    k = int(round(fraction * n))
    if k < 2:
        return image
    out = image.copy()
    chosen = rng.choice(n, size=k, replace=False)
    shuffled = rng.permutation(chosen)
    for a, b in zip(chosen, shuffled, strict=True):
        ay, ax = divmod(int(a), nx)
        by, bx = divmod(int(b), nx)
        out[ay * tile : (ay + 1) * tile, ax * tile : (ax + 1) * tile] = image[
            by * tile : (by + 1) * tile, bx * tile : (bx + 1) * tile
        ]
    return out
