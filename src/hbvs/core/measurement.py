"""What an estimator hands the controller each step: one fixed-shape record."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from hbvs.core.geometry import ScaledPose

NAN = math.nan


@dataclass(frozen=True)
class Measurement:
    """The homography, the epipoles and their quality at one instant.

    Attributes
    ----------
    t : float
        Time of the image, seconds since the start of the run.
    valid : bool
        Whether ``H`` (and so ``h13``, ``h33``) can be used. Controllers never command motion on
        an invalid measurement.
    reason : str
        Why the measurement is invalid (empty when valid).
    H : numpy.ndarray or None
        Homography ``H_cur_from_target`` centred on the principal point and divided by ``h22``
        (the controller's form), shape (3, 3).
    e_cx, e_tx : float
        Horizontal coordinates of the current and target epipoles, centred pixels; ``nan`` where
        they cannot be had (see ``epipole_reason``).
    psi : float
        ``-arctan(e_tx / alpha_x)``, radians, or ``nan``.
    epipole_reason : str
        Why the epipoles are missing (empty when present).
    pose_scaled : ScaledPose or None
        Pose up to the plane distance, where the intrinsics allow it.
    matches, inliers : int
        Feature matches and robust-fit inliers (``-1`` where not applicable, e.g. model mode).
    rms_px : float
        RMS transfer error of the inliers, pixels (``nan`` where not applicable).
    timings : Mapping[str, float]
        Seconds spent per stage of the front end (``capture``, ``features``, ``matching``,
        ``tracking``, ``fit``, ``epipoles``), where measured.
    latency_s : float
        Seconds from the image's capture to the moment the command computed from it acts on
        the wheels, as far as known: the age of the frame when it was measured, plus the
        loop's command delay. Controllers use it to stay stable on a slow machine.
    """

    t: float
    valid: bool
    reason: str = ""
    H: np.ndarray | None = None
    e_cx: float = NAN
    e_tx: float = NAN
    psi: float = NAN
    epipole_reason: str = ""
    pose_scaled: ScaledPose | None = None
    matches: int = -1
    inliers: int = -1
    rms_px: float = NAN
    timings: Mapping[str, float] = field(default_factory=dict)
    latency_s: float = 0.0

    @classmethod
    def invalid(cls, t: float, reason: str) -> Measurement:
        """A measurement that says only why there is none."""
        return cls(t=t, valid=False, reason=reason, epipole_reason=reason)

    @property
    def h13(self) -> float:
        """``h13`` of the centred, ``h22``-scaled homography, pixels (``nan`` if invalid)."""
        return float(self.H[0, 2]) if self.H is not None else NAN

    @property
    def h33(self) -> float:
        """``h33`` of the centred, ``h22``-scaled homography (``nan`` if invalid)."""
        return float(self.H[2, 2]) if self.H is not None else NAN

    @property
    def has_epipoles(self) -> bool:
        """Whether both epipoles are finite numbers."""
        return math.isfinite(self.e_cx) and math.isfinite(self.e_tx)

    def with_timings(self, **timings: float) -> Measurement:
        """This measurement with more stage timings (seconds)."""
        return replace(self, timings={**self.timings, **timings})

    def with_latency(self, latency_s: float) -> Measurement:
        """This measurement with another latency (seconds)."""
        return replace(self, latency_s=latency_s)

    def with_homography_of(self, other: Measurement) -> Measurement:
        """This measurement with the homography (and what derives from it) of ``other``."""
        return replace(self, H=other.H, pose_scaled=other.pose_scaled)
