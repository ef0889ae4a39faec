"""The guard of a refinement: a residual homography fitted to most tracks, judged on the rest.

Every :data:`HOLD_OUT_EVERY`-th track is held out; the residual homography ``R`` is fitted to
the others and kept only when it lowers a robust residual (a truncated RMS) of the held-out
tracks, which it was not fitted to, by more than the tracks' noise explains when asked
(:func:`significant_gain`, a paired test over the held-out tracks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from hbvs.core.errors import EstimationError
from hbvs.core.geometry import transfer_points
from hbvs.vision.homography import fit_homography_dlt

#: Every N-th track (in the order of corner strength) is held out to judge the refinement.
HOLD_OUT_EVERY = 4
#: Fewer held-out tracks than this cannot judge: the input homography is kept.
MIN_HELD_OUT = 8
#: The held-out tracks' residual must fall by this many standard errors of its paired
#: differences (one-sided, about 2.3% of chance acceptances when the refinement changes nothing).
SIGNIFICANCE = 2.0
#: Inlier threshold of the residual homography's robust fit, pixels.
RESIDUAL_THRESHOLD_PX = 1.0


@dataclass(frozen=True)
class Refinement:
    """One rectify-and-track pass and the guard's decision on it.

    Attributes
    ----------
    H : numpy.ndarray
        The homography after the pass (``H_cur_from_target``, ``[2][2] = 1``): the refined one if
        accepted, else the one the pass started from.
    accepted : bool
        Whether the refined homography replaced the input.
    reason : str
        Why it was not (empty when accepted).
    tracks : int
        Corners tracked, held-out ones included.
    held_out : int
        Tracks kept out of the fit to judge it.
    residual_before_px, residual_after_px : float
        Robust residual (:func:`truncated_rms`) of the held-out tracks under the input and the
        refined homography, target pixels (``nan`` where not computed).
    target_points, current_points : numpy.ndarray
        The pass's tracks, N x 2 pixels: target corners, and where they were found in the
        current image (empty when nothing was tracked).
    """

    H: np.ndarray
    accepted: bool
    reason: str = ""
    tracks: int = 0
    held_out: int = 0
    residual_before_px: float = math.nan
    residual_after_px: float = math.nan
    target_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), compare=False)
    current_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), compare=False)


def truncated_losses(R: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Each track's squared transfer distance under ``dst ~ R src``, capped (pixels squared).

    The cap is :data:`RESIDUAL_THRESHOLD_PX` (the truncated quadratic loss of MSAC).
    """
    d = np.linalg.norm(transfer_points(R, src) - dst, axis=1)
    return np.minimum(d, RESIDUAL_THRESHOLD_PX) ** 2


def truncated_rms(R: np.ndarray, src: np.ndarray, dst: np.ndarray) -> float:
    """Robust residual of ``dst ~ R src``, pixels.

    The RMS of the transfer distances, each capped at :data:`RESIDUAL_THRESHOLD_PX` (the
    truncated quadratic loss of MSAC): unlike a median it sees a small shift of every track.
    """
    return float(np.sqrt(np.mean(truncated_losses(R, src, dst))))


def significant_gain(before: np.ndarray, after: np.ndarray, significance: float) -> bool:
    """Whether per-track losses ``after`` are lower than ``before`` beyond their noise.

    A one-sided paired test: the mean of ``before - after`` must exceed ``significance`` standard
    errors of it (and be positive when ``significance`` is 0).
    """
    gain = before - after
    mean = float(gain.mean())
    if significance <= 0 or len(gain) < 2:
        return mean > 0
    return mean > significance * float(gain.std(ddof=1)) / math.sqrt(len(gain))


def _fit_residual(src: np.ndarray, dst: np.ndarray, min_inliers: int) -> np.ndarray | str:
    """The residual homography of the tracks (MAGSAC++, then our DLT on its inliers), or why not.

    The residual motion is small (a pixel or two): no backward check is needed, the robust fit
    rejects the few bad tracks.
    """
    _, mask = cv2.findHomography(src, dst, cv2.USAC_MAGSAC, RESIDUAL_THRESHOLD_PX)
    if mask is None or mask.sum() < min_inliers:
        return "too few tracks agree on a residual homography"
    keep = mask.ravel().astype(bool)
    try:
        R = fit_homography_dlt(src[keep], dst[keep])
    except EstimationError as exc:
        return str(exc)
    return R / R[2, 2]


def judge_tracks(
    src: np.ndarray,
    dst: np.ndarray,
    min_inliers: int,
    *,
    guard: bool = True,
    significance: float = 0.0,
) -> tuple[np.ndarray | None, Refinement]:
    """Fit the residual homography to most tracks and judge it on the rest.

    Every :data:`HOLD_OUT_EVERY`-th track is held out; ``R`` is fitted (MAGSAC++, then our DLT
    on its inliers) to the others. ``R`` is kept when its :func:`truncated_rms` on the held-out
    tracks is below that of the identity (the homography the tracks were measured against), by
    more than ``significance`` standard errors of the tracks' paired differences
    (:func:`significant_gain`).

    Parameters
    ----------
    src, dst : numpy.ndarray
        Tracked points in the target and in the rectified image, N x 2 pixels.
    min_inliers : int
        Fewest inliers ``R`` needs.
    guard : bool
        ``False``: no track is held out and ``R``, fitted to all of them, is kept whenever it
        can be fitted.
    significance : float
        Standard errors by which the held-out loss must fall (0: any fall).

    Returns
    -------
    R : numpy.ndarray or None
        The residual homography (``[2][2] = 1``) if kept, else ``None``.
    evidence : Refinement
        The decision and its numbers (its ``H`` is ``R``, or the identity).
    """
    n = len(src)
    eye = np.eye(3)
    if not guard:
        R = _fit_residual(src, dst, min_inliers) if n >= min_inliers else f"too few tracks: {n}"
        if isinstance(R, str):
            return None, Refinement(eye, False, R, n)
        return R, Refinement(R, True, "", n)
    held = np.arange(n) % HOLD_OUT_EVERY == HOLD_OUT_EVERY - 1
    k = int(held.sum())
    fit_src, fit_dst = src[~held], dst[~held]
    if k < MIN_HELD_OUT or len(fit_src) < min_inliers:
        return None, Refinement(eye, False, f"too few tracks: {n}", n, k)
    R = _fit_residual(fit_src, fit_dst, min_inliers)
    if isinstance(R, str):
        return None, Refinement(eye, False, R, n, k)
    loss_before = truncated_losses(eye, src[held], dst[held])
    loss_after = truncated_losses(R, src[held], dst[held])
    before = math.sqrt(float(loss_before.mean()))
    after = math.sqrt(float(loss_after.mean()))
    if not after < before:
        why = f"held-out residual {after:.3f} px is not below {before:.3f} px"
        return None, Refinement(eye, False, why, n, k, before, after)
    if not significant_gain(loss_before, loss_after, significance):
        why = (
            f"held-out residual {after:.3f} px is below {before:.3f} px by less than "
            f"{significance:g} standard errors"
        )
        return None, Refinement(eye, False, why, n, k, before, after)
    # accepted on the held-out tracks: the homography to use is fitted to all of them (the
    # held-out quarter too), which judged it but need not be left out of it
    full = _fit_residual(src, dst, min_inliers)
    if not isinstance(full, str):
        R = full
    return R, Refinement(R, True, "", n, k, before, after)
