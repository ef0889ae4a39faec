"""Model-mode sensor: the closed-form homography and the true epipoles, with optional noise."""

from __future__ import annotations

import math

import numpy as np

from hbvs.core.errors import EstimationError, GeometryError
from hbvs.core.geometry import (
    decompose_planar,
    epipoles_from_pose,
    euclidean_homography,
    normalise_homography,
    psi_from_epipole,
    transfer_points,
)
from hbvs.core.measurement import Measurement
from hbvs.sim.world import World, visibility_problem
from hbvs.vision.homography import fit_homography_dlt

#: Share of the target image that must be in view for the model fidelity to measure it.
MIN_VISIBLE_FRACTION = 0.1


class ModelSensor:
    """Measurements computed from the world's true pose, without images.

    Noise, when asked for, is physical: the four corners of the target image are transferred
    by the exact homography, disturbed by Gaussian pixel noise, and ``H`` is refitted to them
    (DLT); the epipoles get additive Gaussian noise in pixels.

    Parameters
    ----------
    world : World
        The simulated world.
    homography_noise_px : float
        Standard deviation of the corner noise, pixels (0: exact).
    epipole_noise_px : float
        Standard deviation of the epipole noise, pixels (0: exact).
    rng : numpy.random.Generator
        Source of the noise (seeded by the caller).
    """

    def __init__(
        self,
        world: World,
        homography_noise_px: float = 0.0,
        epipole_noise_px: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.world = world
        self.homography_noise_px = homography_noise_px
        self.epipole_noise_px = epipole_noise_px
        self.rng = rng if rng is not None else np.random.default_rng(0)
        wall = world.wall
        self._normal_ratio = float(wall.normal[0] / wall.normal[2])
        cam = world.camera
        u, v = np.meshgrid(np.linspace(0, cam.width - 1, 9), np.linspace(0, cam.height - 1, 7))
        self._grid = np.column_stack([u.ravel(), v.ravel(), np.ones(u.size)])  # homogeneous

    def visible_fraction(self, H: np.ndarray) -> float:
        """Share of a 9 x 7 grid over the target image that ``H`` maps into the current image."""
        cam = self.world.camera
        hom = self._grid @ H.T
        front = hom[:, 2] > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            pix = hom[:, :2] / hom[:, 2:3]
        return float(np.mean(front & cam.contains(np.nan_to_num(pix, nan=-1.0))))

    def measure(self, t: float) -> Measurement:
        """The measurement at the world's current pose, stamped ``t``."""
        world = self.world
        pose, cam = world.pose, world.camera
        if problem := visibility_problem(pose, world.wall):
            return Measurement.invalid(t, problem)
        H = world.homography()
        if (seen := self.visible_fraction(H)) < MIN_VISIBLE_FRACTION:
            return Measurement.invalid(t, f"the target is out of view ({seen:.0%} of it visible)")
        if self.homography_noise_px > 0.0:
            corners = cam.corners()
            noisy = transfer_points(H, corners)
            noisy += self.rng.normal(0.0, self.homography_noise_px, noisy.shape)
            try:
                H = fit_homography_dlt(corners, noisy)
            except EstimationError as exc:
                return Measurement.invalid(t, f"noisy corners gave no homography: {exc}")
        try:
            Hn = normalise_homography(H, cam.principal_point)
            scaled = decompose_planar(euclidean_homography(H, cam.K), self._normal_ratio)
        except GeometryError as exc:
            return Measurement.invalid(t, f"degenerate homography: {exc}")
        e_cx, e_tx = epipoles_from_pose(pose, cam.alpha_x)
        if self.epipole_noise_px > 0.0:
            e_cx, e_tx = np.array([e_cx, e_tx]) + self.rng.normal(0.0, self.epipole_noise_px, 2)
            e_cx, e_tx = float(e_cx), float(e_tx)
        finite = math.isfinite(e_cx) and math.isfinite(e_tx)
        return Measurement(
            t=t,
            valid=True,
            H=Hn,
            e_cx=e_cx,
            e_tx=e_tx,
            psi=psi_from_epipole(e_tx, cam.alpha_x) if finite else math.nan,
            epipole_reason="" if finite else "the current and target camera centres coincide",
            pose_scaled=scaled,
        )
