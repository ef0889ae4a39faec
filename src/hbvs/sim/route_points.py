"""Points fidelity for routes: key views and frames as projections of the arena's points."""

from __future__ import annotations

from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError
from hbvs.core.geometry import normalise_homography
from hbvs.core.measurement import Measurement
from hbvs.route.sensor import FrameLike
from hbvs.sim.sensors import project
from hbvs.vision.homography import HomographyParams, fit_homography_robust


class PointsRegistrar:
    """Registration of projected points: a key's view is the points it sees (with pixel
    noise), a frame's are projected at its true pose; the shared ones, with a share of wrong
    matches, go through the robust homography fit, which picks one surface as images do.

    Parameters
    ----------
    camera : Camera
        The camera.
    points : numpy.ndarray
        The arena's points, N x 3 metres.
    noise_px, outlier_fraction : float
        Pixel noise of each projection; share of the matches made wrong.
    homography : HomographyParams
        The robust fit.
    rng : numpy.random.Generator
        Noise and outliers.
    """

    def __init__(
        self,
        camera: Camera,
        points: np.ndarray,
        noise_px: float,
        outlier_fraction: float,
        homography: HomographyParams,
        rng: np.random.Generator,
    ) -> None:
        self.camera = camera
        self.points = points
        self.noise_px = noise_px
        self.outlier_fraction = outlier_fraction
        self.homography = homography
        self.rng = rng

    def _seen(self, frame: FrameLike) -> tuple[np.ndarray, np.ndarray]:
        if frame.truth is None:
            raise ValueError("points registration needs the true pose of each frame")
        pix, front = project(self.camera, frame.truth, self.points)
        keep = front & self.camera.contains(pix)
        pix = pix + self.rng.normal(0.0, self.noise_px, pix.shape)
        return pix, keep

    def view(self, frame: FrameLike) -> Any:
        """The key's projected points (noisy) and which it sees."""
        return self._seen(frame)

    def register(self, view: Any, frame: FrameLike) -> Measurement:
        """The frame's points against the key's: the robust fit's homography."""
        key_pix, key_keep = view
        pix, keep = self._seen(frame)
        both = key_keep & keep
        target, current = key_pix[both], pix[both].copy()
        cam = self.camera
        n_out = int(round(self.outlier_fraction * len(current)))
        if n_out:
            idx = self.rng.choice(len(current), n_out, replace=False)
            current[idx] = self.rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (n_out, 2))
        try:
            fit = fit_homography_robust(target, current, self.homography, (cam.width, cam.height))
        except EstimationError as exc:
            return Measurement.invalid(frame.t, str(exc))
        return Measurement(
            t=frame.t,
            valid=True,
            H=normalise_homography(fit.H, cam.principal_point),
            matches=fit.matches,
            inliers=fit.n_inliers,
            rms_px=fit.rms_px,
        )
