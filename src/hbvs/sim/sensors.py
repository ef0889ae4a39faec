"""The simulator's camera-in-the-loop sensors: ``points`` and ``image``.

``points``: projected wall points, then the real robust fit. ``image``: a rendered image, then
the full vision front end. Both look at the world's true pose and share the faults and the
interpretation of the fitted homography with the real pipeline, so only the way the matches
come about differs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import cv2
import numpy as np

from hbvs.config.sections import FaultParams
from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError
from hbvs.core.geometry import Pose, rotation
from hbvs.core.measurement import Measurement
from hbvs.runtime.step import Sight
from hbvs.sim.faults import scramble_tiles
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.world import World
from hbvs.vision.estimator import Estimate, Estimator
from hbvs.vision.features import Matches
from hbvs.vision.homography import HomographyParams, fit_homography_robust
from hbvs.vision.interpret import Interpreter


def project(camera: Camera, pose: Pose, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ideal pixel projections of target-frame points, and whether each is in front.

    ``X`` is N x 3 metres; returns N x 2 pixels and an N boolean mask.
    """
    Xc = (rotation(pose.phi) @ (X - np.array([pose.x, 0.0, pose.z])).T).T
    front = Xc[:, 2] > 1e-6
    uv = (camera.K @ Xc.T).T
    with np.errstate(divide="ignore", invalid="ignore"):
        pix = uv[:, :2] / uv[:, 2:3]
    return pix, front


class ImageSensor:
    """Render the camera image at the true pose, then run the vision front end on it.

    Parameters
    ----------
    world : World
        The simulated world (its pose is read each step).
    renderer : Renderer
        Draws the scene.
    estimator : Estimator
        The front end, built on the target image.
    effects : SensorEffects
        Noise, blur and exposure of the simulated camera.
    faults : FaultParams
        Faults to inject.
    rng : numpy.random.Generator
        Source of sensor noise and faults.
    """

    def __init__(
        self,
        world: World,
        renderer: Renderer,
        estimator: Estimator,
        effects: SensorEffects,
        faults: FaultParams,
        rng: np.random.Generator,
    ) -> None:
        self.world = world
        self.renderer = renderer
        self.estimator = estimator
        self.effects = effects
        self.faults = faults
        self.rng = rng
        self.last_estimate: Estimate | None = None

    def image(self, t: float) -> np.ndarray:
        """The camera image at the world's pose at time ``t``, faults included."""
        fx = self.effects
        gain = self.faults.gain(t)
        effects = replace(fx, gain=fx.gain * gain)
        img = self.renderer.render(self.world.pose, effects, self.rng)
        cam = self.renderer.camera
        if (box := self.faults.occluder_px(t, cam.width, cam.height)) is not None:
            x0, y0, x1, y1 = box
            img[y0:y1, x0:x1] = 30
        if self.faults.burst(t):
            img = scramble_tiles(img, self.faults.outlier_burst_fraction, self.rng)
        return img

    def sense(self, t: float) -> Sight:
        """The image at time ``t``, its estimate and measurement (a dropped frame has none)."""
        if self.faults.dropped(self.rng):
            self.last_estimate = None
            return Sight(Measurement.invalid(t, "frame dropped"))
        image = self.image(t)
        estimate = self.last_estimate = self.estimator.estimate(image, t)
        return Sight(estimate.measurement, image, estimate)

    def measure(self, t: float) -> Measurement:
        """The measurement of the image at time ``t``."""
        return self.sense(t).measurement


class PointsSensor:
    """Project wall points, add pixel noise and outliers, fit the homography robustly.

    Parameters
    ----------
    world : World
        The simulated world.
    points : numpy.ndarray
        Wall points (N x 3, target frame, metres): the scene's features.
    interpreter : Interpreter
        Turns the fitted homography into a measurement (epipoles, scaled pose).
    noise_px : float
        Pixel noise (standard deviation) on every projection, target and current.
    outlier_fraction : float
        Share of the current points replaced by random image positions each step.
    homography : HomographyParams
        The robust fit's settings.
    faults : FaultParams
        Faults to inject (the exposure jump does not affect points).
    rng : numpy.random.Generator
        Source of noise, outliers and faults.
    rig_points : numpy.ndarray, optional
        The rig's inner corners (target frame, metres), in the order the interpreter's rig
        model was built from.
    """

    def __init__(
        self,
        world: World,
        points: np.ndarray,
        interpreter: Interpreter,
        noise_px: float,
        outlier_fraction: float,
        homography: HomographyParams,
        faults: FaultParams,
        rng: np.random.Generator,
        rig_points: np.ndarray | None = None,
    ) -> None:
        self.world = world
        self.camera = world.camera
        self.interpreter = interpreter
        self.noise_px = noise_px
        self.outlier_fraction = outlier_fraction
        self.homography = homography
        self.faults = faults
        self.rng = rng
        self.rig_points = rig_points
        target, front = project(self.camera, Pose(0.0, 0.0, 0.0), points)
        seen = front & self.camera.contains(target)
        self.points = points[seen]
        self.target = target[seen] + rng.normal(0.0, noise_px, target[seen].shape)
        self._frame = 0
        self.last_matches: Matches | None = None
        self.last_estimate: Estimate | None = None
        self._distractors = np.zeros((0, 3))
        self._false_matches = 0

    def distract(self, points: np.ndarray, per_frame: int) -> None:
        """Add textured surfaces that are not the target (a room's walls and floor).

        Each frame, up to ``per_frame`` of the ``points`` (N x 3, target frame, metres) that
        are in view become spurious matches: a random target feature paired with the
        distractor's image position, as a ratio test lets a few through between pages of print.
        """
        self._distractors = np.asarray(points, dtype=float).reshape(-1, 3)
        self._false_matches = int(per_frame)

    def _spurious(self) -> tuple[np.ndarray, np.ndarray]:
        """Spurious matches from the distractors in view: (target points, current points)."""
        if not self._false_matches or not len(self._distractors):
            return np.zeros((0, 2)), np.zeros((0, 2))
        cam = self.camera
        pix, front = project(cam, self.world.pose, self._distractors)
        seen = np.flatnonzero(front & cam.contains(pix))
        if not len(seen):
            return np.zeros((0, 2)), np.zeros((0, 2))
        pick = self.rng.choice(seen, min(self._false_matches, len(seen)), replace=False)
        fake = self.rng.choice(len(self.target), len(pick))
        return self.target[fake], pix[pick]

    def _matches(self, t: float) -> Matches:
        cam = self.camera
        pix, front = project(cam, self.world.pose, self.points)
        keep = front & cam.contains(pix)
        if (box := self.faults.occluder_px(t, cam.width, cam.height)) is not None:
            x0, y0, x1, y1 = box
            keep &= ~((pix[:, 0] >= x0) & (pix[:, 0] < x1) & (pix[:, 1] >= y0) & (pix[:, 1] < y1))
        current = pix[keep] + self.rng.normal(0.0, self.noise_px, (int(keep.sum()), 2))
        fraction = (
            self.faults.outlier_burst_fraction if self.faults.burst(t) else self.outlier_fraction
        )
        n_out = int(round(fraction * len(current)))
        if n_out:
            idx = self.rng.choice(len(current), n_out, replace=False)
            current[idx] = self.rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (n_out, 2))
        target = self.target[keep]
        if self._false_matches:
            fake_t, fake_c = self._spurious()
            target, current = np.vstack([target, fake_t]), np.vstack([current, fake_c])
        return Matches(target, current, np.zeros(len(current)))

    def _rig_corners(self) -> Callable[[], np.ndarray]:
        def corners() -> np.ndarray:
            if self.rig_points is None:
                raise EstimationError("no rig in this scene")
            pix, front = project(self.camera, self.world.pose, self.rig_points)
            if not (front.all() and self.camera.contains(pix, 4.0).all()):
                raise EstimationError("the rig is not fully in view")
            return pix + self.rng.normal(0.0, self.noise_px, pix.shape)

        return corners

    def sense(self, t: float) -> Sight:
        """The measurement at the world's current pose, with the estimate behind it (no image)."""
        frame = self._frame
        self._frame += 1
        self.last_estimate = None  # nothing of this frame yet
        if self.faults.dropped(self.rng):
            return Sight(Measurement.invalid(t, "frame dropped"))
        m = self._matches(t)
        self.last_matches = m
        try:
            fit = fit_homography_robust(
                m.target, m.current, self.homography, (self.camera.width, self.camera.height)
            )
        except EstimationError as exc:
            return Sight(Measurement.invalid(t, str(exc)))
        est = self.last_estimate = self.interpreter.interpret(
            t, frame, fit.H, fit, m, self._rig_corners()
        )
        return Sight(est.measurement, None, est)

    def measure(self, t: float) -> Measurement:
        """The measurement at the world's current pose."""
        return self.sense(t).measurement


def sample_wall_points(
    width_m: float,
    height_m: float,
    centre: np.ndarray,
    u: np.ndarray,
    n: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """``n`` points spread uniformly over a wall (target frame, N x 3 metres)."""
    a = rng.uniform(-0.5 * width_m, 0.5 * width_m, n)
    b = rng.uniform(-0.5 * height_m, 0.5 * height_m, n)
    return centre + np.outer(a, u) + np.outer(b, [0.0, 1.0, 0.0])


def draw_camera_panel(
    image: np.ndarray | None, estimate: Estimate | None, camera: Camera
) -> np.ndarray:
    """The camera view for a video frame: the image, inlier matches and the target's outline."""
    panel = (
        np.full((camera.height, camera.width, 3), 40, np.uint8)
        if image is None
        else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    )
    if estimate is not None and estimate.matches is not None and estimate.fit is not None:
        for q in estimate.matches.current[estimate.fit.inliers]:
            cv2.circle(panel, (int(round(q[0])), int(round(q[1]))), 2, (0, 200, 0), -1, cv2.LINE_AA)
    if estimate is not None and estimate.H_pixels is not None:
        pts = cv2.perspectiveTransform(
            camera.corners().reshape(-1, 1, 2), estimate.H_pixels
        ).reshape(-1, 2)
        pts = np.clip(pts, -5 * camera.width, 5 * camera.width)
        cv2.polylines(panel, [np.round(pts).astype(np.int32)], True, (255, 120, 0), 2, cv2.LINE_AA)
    return panel
