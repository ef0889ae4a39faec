"""From a fitted homography (and its matches) to the controller's Measurement.

Shared by every front end that produces a homography: the image estimator and the simulator's
points mode. It keeps the state that spans frames: the wall-normal tracker and the held rig
epipoles.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError, GeometryError
from hbvs.core.geometry import (
    ScaledPose,
    decompose_planar,
    euclidean_homography,
    normal_candidates,
    normalise_homography,
    psi_from_epipole,
)
from hbvs.core.measurement import Measurement
from hbvs.vision.epipolar import epipoles_from_fundamental, fit_fundamental_robust
from hbvs.vision.features import Matches
from hbvs.vision.guard import Refinement
from hbvs.vision.homography import HomographyFit
from hbvs.vision.params import EstimatorParams
from hbvs.vision.rig import RigModel

#: Scaled translation below which the homography gives no epipole (the centres nearly coincide).
MIN_SCALED_TRANSLATION = 1e-4
#: Scaled translation |p|/d below which a frame's candidate normals are noise.
MIN_NORMAL_TRANSLATION = 0.1
#: Candidate normals closer than this (radians of tilt) do not tell the true one apart.
MIN_NORMAL_SEPARATION = math.radians(8.0)
#: A frame whose candidates all lie this close (radians) to a remembered frame's adds nothing.
MIN_VIEW_CHANGE = math.radians(1.0)
#: Largest wall tilt a candidate normal may have (radians; the configuration's bound).
MAX_TILT = math.radians(80.0)
#: Candidates of two frames this close (radians) count as the same normal.
CONSENSUS_TOL = math.radians(1.5)


class NormalTracker:
    """Which wall normal the frames agree on.

    Each translating frame gives two candidate normal ratios ``n_x / n_z``; the true one is the
    same in every frame, the spurious one moves with the translation (frames that repeat a
    remembered pair are skipped, frames too close to the target to tell the two apart are not
    used). Taking from each frame the candidate nearest to a given value makes a chain; the
    chain with the smallest robust spread is the true normal's, decisively so when there are
    at least three frames and the other chain spreads more than twice as much (and more than
    ``CONSENSUS_TOL``). Otherwise (a straight approach keeps the spurious normal steady too)
    the chain nearer the prior is taken. The estimate is the chain's median; before any frame
    separates its candidates, the prior itself.
    """

    def __init__(self, prior_ratio: float, memory: int = 60) -> None:
        self.prior = prior_ratio
        self.frames: deque[tuple[float, float]] = deque(maxlen=memory)
        self.estimate = prior_ratio

    def _new_view(self, a: float, b: float) -> bool:
        """Whether a candidate pair differs from every remembered one (in some candidate).

        Frames from (nearly) the same pose repeat both candidates, the spurious one included,
        and would make it look as constant as the true one: they are not remembered.
        """
        for p, q in self.frames:
            same = max(abs(a - p), abs(b - q)) < MIN_VIEW_CHANGE
            swapped = max(abs(a - q), abs(b - p)) < MIN_VIEW_CHANGE
            if same or swapped:
                return False
        return True

    def update(self, candidates: list[tuple[float, float]]) -> float:
        """Add one frame's candidates; return the current estimate of ``n_x / n_z``.

        The estimate depends only on the remembered frames: a frame that adds none (at rest,
        or repeating a view) leaves it as it was.
        """
        added = False
        if len(candidates) == 2:
            a, b = (math.atan(r) for _, r in candidates)
            plausible = max(abs(a), abs(b)) <= MAX_TILT  # walls at a grazing angle: not a view
            if plausible and abs(a - b) >= MIN_NORMAL_SEPARATION and self._new_view(a, b):
                self.frames.append((a, b))
                added = True
        if not self.frames:
            return self.prior
        if not added:
            return self.estimate
        pool = np.array(self.frames)
        prior = math.atan(self.prior)
        rows = np.arange(len(pool))
        # each candidate value anchors a chain: every frame's candidate nearest to it; the true
        # normal's chain is the steadiest (the spurious candidate moves with the translation)
        best: tuple[float, float, np.ndarray, np.ndarray] | None = None
        for v in pool.ravel():
            pick = np.argmin(np.abs(pool - v), axis=1)
            chain, other = pool[rows, pick], pool[rows, 1 - pick]
            key = (_robust_spread(chain), abs(float(np.median(chain)) - prior))
            if best is None or key < best[:2]:
                best = (*key, chain, other)
        assert best is not None
        chain, other = best[2], best[3]
        decisive = len(pool) >= 3 and _robust_spread(other) > max(
            2.0 * _robust_spread(chain), CONSENSUS_TOL
        )
        if not decisive and abs(np.median(other) - prior) < abs(np.median(chain) - prior):
            # both chains steady (a straight approach) or too few frames: the prior decides
            chain = other
        self.estimate = math.tan(float(np.median(chain)))
        return self.estimate


def _robust_spread(values: np.ndarray) -> float:
    """A spread that one wild value does not inflate: 1.4826 times the median absolute
    deviation (the standard deviation for normal noise); 0 for a single value.
    """
    if len(values) < 2:
        return 0.0
    return 1.4826 * float(np.median(np.abs(values - np.median(values))))


@dataclass
class Estimate:
    """Everything the front end found in one image (for the CLI, drawings and logs).

    Attributes
    ----------
    measurement : Measurement
        What the controller gets.
    H_pixels : numpy.ndarray or None
        Pixel homography ``H_cur_from_target`` (undistorted pixels), ``[2][2] = 1``.
    fit : HomographyFit or None
        Matches, inliers and residual of the robust fit.
    matches : Matches or None
        The correspondences (undistorted pixels).
    wall_tilt : float or None
        The wall's turn (radians) the decomposition used.
    timings_s : dict of str to float
        Seconds spent per stage: features, matching, fit, epipoles.
    refinements : tuple of Refinement
        Each rectify-and-track pass and whether the guard kept its homography.
    """

    measurement: Measurement
    H_pixels: np.ndarray | None = None
    fit: HomographyFit | None = None
    matches: Matches | None = None
    wall_tilt: float | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    refinements: tuple[Refinement, ...] = ()

    def to_dict(self, camera: Camera, calibrated: bool, source: str) -> dict[str, Any]:
        """The estimate as a JSON document (``hbvs estimate --json``).

        Parameters
        ----------
        camera : Camera
            The camera the estimate was made with (its principal point is reported).
        calibrated : bool
            Whether ``camera`` is a real calibration; without one the epipoles, psi and the
            pose are ``None``, with the reason in ``reasons``.
        source : str
            The epipole source that was asked for.
        """
        m = self.measurement
        fit = self.fit
        reasons: dict[str, str] = {}
        doc: dict[str, Any] = {
            "valid": m.valid,
            "H_pixels": self.H_pixels.tolist() if self.H_pixels is not None else None,
            "matches": fit.matches if fit is not None else len(self.matches or ()),
            "inliers": fit.n_inliers if fit is not None else 0,
            "inlier_ratio": fit.inlier_ratio if fit is not None else 0.0,
            "rms_px": fit.rms_px if fit is not None else None,
            "h13": _finite_or_none(m.h13),
            "h33": _finite_or_none(m.h33),
            "principal_point": list(camera.principal_point),
            "epipoles_source": source if calibrated else None,
        }
        if not calibrated:
            why = "needs --calibration (the intrinsics)"
            for key in ("e_cx", "e_tx", "psi_deg", "pose_scaled", "wall_tilt_deg"):
                doc[key] = None
                reasons[key] = why
            doc["reasons"] = reasons
            return doc
        for key, value in (("e_cx", m.e_cx), ("e_tx", m.e_tx), ("psi_deg", math.degrees(m.psi))):
            doc[key] = _finite_or_none(value)
            if doc[key] is None:
                reasons[key] = m.epipole_reason or "undefined"
        ps = m.pose_scaled
        doc["pose_scaled"] = (
            {"x_over_d": ps.x_over_d, "z_over_d": ps.z_over_d, "phi_deg": math.degrees(ps.phi)}
            if ps is not None
            else None
        )
        if ps is None:
            reasons["pose_scaled"] = m.reason or "undefined"
        doc["wall_tilt_deg"] = math.degrees(self.wall_tilt) if self.wall_tilt is not None else None
        doc["reasons"] = reasons
        return doc


def _finite_or_none(value: float) -> float | None:
    return float(value) if value is not None and math.isfinite(value) else None


class Interpreter:
    """Decomposes homographies into measurements, frame after frame.

    Parameters
    ----------
    camera : Camera
        Intrinsics.
    params : EstimatorParams
        Epipole source, wall-normal prior, fundamental and rig settings.
    rig : RigModel or None
        The board, for the ``rig`` source.
    """

    def __init__(self, camera: Camera, params: EstimatorParams, rig: RigModel | None) -> None:
        if params.epipoles == "rig" and rig is None:
            raise EstimationError("the rig epipole source needs a rig in the target view")
        self.camera = camera
        self.params = params
        self.rig = rig
        self.normals = NormalTracker(math.tan(math.radians(params.wall_tilt_deg)))
        self._held: tuple[float, float, str] | None = None  # last rig epipoles

    def interpret(
        self,
        t: float,
        frame: int,
        H: np.ndarray,
        fit: HomographyFit,
        matches: Matches,
        rig_corners: Callable[[], np.ndarray] | None = None,
    ) -> Estimate:
        """The estimate of one frame from its pixel homography ``H_cur_from_target``.

        ``rig_corners`` gives the board's corners in the current image (called only on the
        frames where the rig is used).
        """
        cam = self.camera
        quality = {"matches": fit.matches, "inliers": fit.n_inliers, "rms_px": fit.rms_px}
        try:
            Hn = normalise_homography(H, cam.principal_point)
            M = euclidean_homography(H, cam.K)
            if self.params.estimate_normal:
                # a frame tells the normals apart only with enough translation; judged with the
                # prior, not the estimate, so that a wrong estimate cannot feed itself
                rough = decompose_planar(M, self.normals.prior)
                moved = math.hypot(rough.x_over_d, rough.z_over_d) >= MIN_NORMAL_TRANSLATION
                ratio = self.normals.update(normal_candidates(M) if moved else [])
            else:
                ratio = self.normals.prior
            pose = decompose_planar(M, ratio)
        except GeometryError as exc:
            return Estimate(
                Measurement.invalid(t, f"degenerate homography: {exc}"), H, fit, matches
            )
        e_cx, e_tx, reason = self._epipoles(frame, H, matches, pose, rig_corners)
        finite = math.isfinite(e_cx) and math.isfinite(e_tx)
        m = Measurement(
            t=t,
            valid=True,
            H=Hn,
            e_cx=e_cx,
            e_tx=e_tx,
            psi=psi_from_epipole(e_tx, cam.alpha_x) if math.isfinite(e_tx) else math.nan,
            epipole_reason="" if finite else reason,
            pose_scaled=pose,
            **quality,
        )
        return Estimate(m, H, fit, matches, math.atan(ratio))

    def _epipoles(
        self,
        frame: int,
        H: np.ndarray,
        matches: Matches,
        pose: ScaledPose,
        rig_corners: Callable[[], np.ndarray] | None,
    ) -> tuple[float, float, str]:
        nan = math.nan
        source = self.params.epipoles
        if source == "homography":
            if math.hypot(pose.x_over_d, pose.z_over_d) < MIN_SCALED_TRANSLATION:
                return nan, nan, "the camera is at the target position: the epipoles are undefined"
            e_cx, e_tx = pose.epipoles(self.camera.alpha_x)
            return e_cx, e_tx, "an epipole is at infinity"
        x0 = self.camera.principal_point[0]
        if source == "fundamental":
            try:
                F = fit_fundamental_robust(
                    matches.target, matches.current, self.params.fundamental, H
                )
            except EstimationError as exc:
                return nan, nan, str(exc)
            e_c, e_t = epipoles_from_fundamental(F.F)
            return float(e_c[0] - x0), float(e_t[0] - x0), "an epipole is at infinity"
        # rig: every N-th frame, held in between
        if frame % self.params.rig.every == 0 or self._held is None:
            try:
                if self.rig is None or rig_corners is None:
                    raise EstimationError("no rig corners in this frame")
                rig = self.rig.epipoles(rig_corners())
                self._held = (rig.e_cx, rig.e_tx, "")
            except EstimationError as exc:
                self._held = None
                return nan, nan, str(exc)
        return self._held
