"""The camera image at any pose: exact for planes (a homography warp of each texture).

Each plane is warped with the homography from its texture to the image. Minification is
filtered by drawing from the texture's mip level that matches the scale at the image centre,
so that a distant wall does not alias. A pixel shows a plane only where its ray meets the plane
in front of the camera. Sensor effects (lens distortion, blur, exposure, noise) follow, in that
order.

The work per image is kept to what the view needs: a plane wholly in front of the camera needs
no per-pixel test of which side of the camera a ray meets it; the first plane drawn over the
plain background is warped straight onto it (the warp's border is the background); later planes
are warped and blended only inside the box their outline and its filtered border can reach.
Edges are blended by the plane's coverage (the warp of an all-255 image) over the colour
premultiplied by it (the texture warped over a black border). Each warp is of one 8-bit channel
(OpenCV interpolates those to within half a grey level of an exact bilinear warp). The Gaussian
noise is drawn by inverse-CDF lookup of 16-bit uniform draws (the normal distribution's
quantiles at 65,536 levels, tails cut at 4.3 standard deviations), and the final rounding to 8
bits is one saturating OpenCV add (round half to even, as ``numpy.round``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from statistics import NormalDist

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, rotation
from hbvs.sim.scene import Scene, TexturedPlane

#: Nearest depth drawn, metres.
NEAR_M = 1e-3
#: Uniform draws per noise sample, bits (the noise takes one of ``2**NOISE_BITS`` values).
NOISE_BITS = 16


@dataclass(frozen=True)
class SensorEffects:
    """What the camera does to the ideal image.

    Attributes
    ----------
    noise_std : float
        Standard deviation of additive Gaussian noise, grey levels.
    blur_sigma : float
        Gaussian blur, pixels (0: none).
    gain, offset : float
        Exposure: ``out = gain * in + offset`` (grey levels).
    gamma : float
        Tone curve after the exposure: ``out = 255 (in / 255) ** gamma`` (1: none).
    """

    noise_std: float = 0.0
    blur_sigma: float = 0.0
    gain: float = 1.0
    offset: float = 0.0
    gamma: float = 1.0


@functools.cache
def _normal_quantiles() -> np.ndarray:
    """The standard normal's quantiles at the centres of ``2**NOISE_BITS`` equal bins."""
    n = 1 << NOISE_BITS
    inv = NormalDist().inv_cdf
    return np.array([inv((i + 0.5) / n) for i in range(n)], np.float32)


@functools.lru_cache(maxsize=8)
def _noise_table(std: float) -> np.ndarray:
    table = _normal_quantiles() * np.float32(std)
    table.setflags(write=False)
    return table


def gaussian_noise(rng: np.random.Generator, std: float, shape: tuple[int, int]) -> np.ndarray:
    """Zero-mean Gaussian noise of ``std`` grey levels (float32, ``shape``), from ``rng``.

    Each sample is the normal quantile of a 16-bit uniform draw: the same seed gives the same
    noise, and it is four times faster than numpy's normal generator at image sizes.
    """
    n = int(np.prod(shape))
    codes = np.frombuffer(rng.bytes(2 * n), dtype=np.uint16)
    return _noise_table(float(std)).take(codes).reshape(shape)


def texture_to_image(plane: TexturedPlane, camera: Camera, pose: Pose) -> np.ndarray:
    """Homography from texture pixels (level 0) to ideal image pixels at ``pose``."""
    p = np.array([pose.x, 0.0, pose.z])
    R = rotation(pose.phi)
    A = np.column_stack([plane.u / plane.ppm, plane.v / plane.ppm, plane.origin - p])
    return camera.K @ R @ A


def _clip_front(points_cam: np.ndarray, near: float) -> np.ndarray:
    """Clip a convex polygon (N x 3, camera frame) to ``z >= near`` (Sutherland-Hodgman)."""
    out = []
    n = len(points_cam)
    for i in range(n):
        a, b = points_cam[i], points_cam[(i + 1) % n]
        a_in, b_in = a[2] >= near, b[2] >= near
        if a_in:
            out.append(a)
        if a_in != b_in:
            s = (near - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out)


def _mip_level(H: np.ndarray, camera: Camera, plane: TexturedPlane) -> int:
    """Mip level whose pixels are about one image pixel at the image centre (or plane centre)."""
    Hinv = np.linalg.inv(H)
    u, v = camera.principal_point
    q = Hinv @ np.array([u, v, 1.0])
    h, w = plane.texture.shape[:2]
    if q[2] <= 0 or not (0 <= q[0] / q[2] < w and 0 <= q[1] / q[2] < h):
        c = H @ np.array([(w - 1) / 2, (h - 1) / 2, 1.0])
        if c[2] <= 0:
            return 0
        u, v = c[0] / c[2], c[1] / c[2]
        q = Hinv @ np.array([u, v, 1.0])
    # Jacobian of the image -> texture map at (u, v)
    x, y, s = q
    J = np.array(
        [
            [Hinv[0, 0] * s - x * Hinv[2, 0], Hinv[0, 1] * s - x * Hinv[2, 1]],
            [Hinv[1, 0] * s - y * Hinv[2, 0], Hinv[1, 1] * s - y * Hinv[2, 1]],
        ]
    ) / (s * s)
    scale = math.sqrt(abs(np.linalg.det(J)))
    return max(0, math.floor(math.log2(scale))) if scale > 1.0 else 0


@dataclass(frozen=True)
class PlaneView:
    """How one plane appears in one image.

    Attributes
    ----------
    plane : TexturedPlane
        The plane.
    level : int
        The mip level drawn.
    H : numpy.ndarray
        Homography from the level's texture pixels to image pixels.
    box : tuple of int
        ``(x0, y0, x1, y1)``: the image pixels (``x0 <= x < x1``) the plane or its one-texel
        filtered border can reach.
    in_front : bool
        Whether the whole plane, border included, lies in front of the camera (then no pixel
        can see its far side through the warp).
    """

    plane: TexturedPlane
    level: int
    H: np.ndarray
    box: tuple[int, int, int, int]
    in_front: bool


def _to_camera(points: np.ndarray, pose: Pose) -> np.ndarray:
    return (rotation(pose.phi) @ (points - np.array([pose.x, 0.0, pose.z])).T).T


def _outline(points_cam: np.ndarray, camera: Camera) -> np.ndarray | None:
    """Image outline (N x 2 pixels) of a camera-frame polygon's part in front, or ``None``."""
    front = _clip_front(points_cam, NEAR_M)
    if len(front) < 3:
        return None
    proj = (camera.K @ front.T).T
    return proj[:, :2] / proj[:, 2:3]


def plane_view(plane: TexturedPlane, camera: Camera, pose: Pose) -> PlaneView | None:
    """How ``plane`` appears from ``pose``, or ``None`` when no part of it is in view."""
    poly = _outline(_to_camera(plane.corners(), pose), camera)
    w, h = camera.width, camera.height
    if poly is None or (
        poly[:, 0].max() < 0
        or poly[:, 0].min() > w - 1
        or poly[:, 1].max() < 0
        or poly[:, 1].min() > h - 1
    ):
        return None
    H0 = texture_to_image(plane, camera, pose)
    level = plane.clamp_level(_mip_level(H0, camera, plane))
    f = 2.0**level
    # cv2.pyrDown centres level-L pixel i on level-0 pixel f i
    H = H0 @ np.diag([f, f, 1.0])
    # the warp's bilinear filter reaches one level-L texel beyond the texture's pixel centres
    lh, lw = plane.level(level).shape[:2]
    grown = np.array([[-1, -1], [lw, -1], [lw, lh], [-1, lh]], float) * f
    grown_cam = _to_camera(plane.point(grown), pose)
    reach = _outline(grown_cam, camera)
    if reach is None:  # cannot happen while the plane itself is in view; draw everywhere then
        box = (0, 0, w, h)
    else:
        lo = np.floor(np.nan_to_num(reach.min(axis=0), nan=0.0, neginf=0.0)) - 1
        hi = np.ceil(np.nan_to_num(reach.max(axis=0), nan=w, posinf=w)) + 2
        box = (
            int(np.clip(lo[0], 0, w)),
            int(np.clip(lo[1], 0, h)),
            int(np.clip(hi[0], 0, w)),
            int(np.clip(hi[1], 0, h)),
        )
    return PlaneView(plane, level, H, box, bool(grown_cam[:, 2].min() >= NEAR_M))


def _depth(plane: TexturedPlane, pose: Pose) -> float:
    return float(_to_camera(plane.corners().mean(axis=0, keepdims=True), pose)[0, 2])


def _draw_over_background(view: PlaneView, size: tuple[int, int], background: float) -> np.ndarray:
    """The first plane over the plain background: one warp, its border the background."""
    tex = view.plane.level(view.level)
    out = cv2.warpPerspective(
        tex,
        view.H,
        size,
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=background,
    )
    return out.astype(np.float32)


def _blend(canvas: np.ndarray, view: PlaneView) -> None:
    """Draw one plane over ``canvas`` (float32, in place) inside the plane's box.

    The texture warped over a black border is the plane's colour premultiplied by its coverage
    (the warp of an all-255 image): ``canvas (1 - coverage) + colour`` is the "over" operator.
    """
    x0, y0, x1, y1 = view.box
    if x1 <= x0 or y1 <= y0:
        return
    shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
    H = shift @ view.H
    size = (x1 - x0, y1 - y0)
    warp = {"flags": cv2.INTER_LINEAR, "borderMode": cv2.BORDER_CONSTANT, "borderValue": 0}
    colour = cv2.warpPerspective(view.plane.level(view.level), H, size, **warp)
    cover = cv2.warpPerspective(view.plane.coverage(view.level), H, size, **warp)
    alpha = cover.astype(np.float32) * np.float32(1.0 / 255.0)
    paint = colour.astype(np.float32)
    if not view.in_front:
        # a pixel sees the plane in front of the camera where the third coordinate of
        # H^-1 (u, v, 1) is positive (it is 1 / depth); elsewhere the warp would show points
        # behind the camera
        Hinv = np.linalg.inv(H)
        u = np.arange(size[0], dtype=np.float32)
        v = np.arange(size[1], dtype=np.float32)[:, None]
        front = (Hinv[2, 0] * u + Hinv[2, 1] * v + Hinv[2, 2]) > 0
        alpha *= front
        paint *= front
    roi = canvas[y0:y1, x0:x1]
    roi *= 1.0 - alpha
    roi += paint


class Renderer:
    """Images of a scene from a camera at any pose.

    Parameters
    ----------
    scene : Scene
        Planes and background.
    camera : Camera
        The camera; its distortion, if any, is applied to the rendered image.
    effects : SensorEffects
        Blur, exposure and noise.
    rng : numpy.random.Generator, optional
        Source of the sensor noise (seeded by the caller).
    """

    def __init__(
        self,
        scene: Scene,
        camera: Camera,
        effects: SensorEffects | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.scene = scene
        self.camera = camera
        self.effects = effects or SensorEffects()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._distort_maps: tuple[np.ndarray, np.ndarray] | None = None

    def views(self, pose: Pose) -> list[PlaneView]:
        """The planes in view from ``pose``, far to near (the order they are drawn in)."""
        planes = sorted(self.scene.planes, key=lambda pl: _depth(pl, pose), reverse=True)
        return [v for v in (plane_view(pl, self.camera, pose) for pl in planes) if v is not None]

    def ideal(self, pose: Pose) -> np.ndarray:
        """The noise-free, distortion-free image (float32 grey levels)."""
        cam = self.camera
        background = float(self.scene.background)
        canvas = None
        for view in self.views(pose):
            if canvas is None and view.in_front:
                canvas = _draw_over_background(view, (cam.width, cam.height), background)
                continue
            if canvas is None:
                canvas = np.full((cam.height, cam.width), background, np.float32)
            _blend(canvas, view)
        if canvas is None:
            canvas = np.full((cam.height, cam.width), background, np.float32)
        return canvas

    def render(
        self,
        pose: Pose,
        effects: SensorEffects | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The camera's 8-bit grey image at ``pose``.

        Sensor noise is drawn from ``rng`` when given, else from the renderer's own generator.
        """
        fx = self.effects if effects is None else effects
        rng = self.rng if rng is None else rng
        maps = self._distortion_maps() if self.camera.has_distortion else None
        return sensor_image(self.ideal(pose), fx, rng, maps)

    def _distortion_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """For each pixel of the distorted image, where it lies in the ideal image."""
        if self._distort_maps is None:
            self._distort_maps = distortion_maps(self.camera)
        return self._distort_maps


def distortion_maps(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """For each pixel of ``camera``'s distorted image, where it lies in the ideal image
    (``cv2.remap``'s maps, float32 pixels).
    """
    u, v = np.meshgrid(np.arange(camera.width, dtype=np.float64), np.arange(camera.height))
    ideal = camera.undistort_points(np.column_stack([u.ravel(), v.ravel()]))
    mx = ideal[:, 0].reshape(u.shape).astype(np.float32)
    my = ideal[:, 1].reshape(u.shape).astype(np.float32)
    return mx, my


def sensor_image(
    ideal: np.ndarray,
    effects: SensorEffects,
    rng: np.random.Generator,
    distortion: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """What the camera makes of an ideal image (float32 grey levels): lens distortion (with
    :func:`distortion_maps`), blur, exposure, tone curve and noise, rounded to 8 bits.
    """
    fx = effects
    img = ideal
    if distortion is not None:
        img = cv2.remap(img, *distortion, cv2.INTER_LINEAR)
    if fx.blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), fx.blur_sigma)
    if fx.gain != 1.0 or fx.offset != 0.0:
        img = img * fx.gain + fx.offset
    if fx.gamma != 1.0:
        img = 255.0 * (np.clip(img, 0.0, 255.0) / 255.0) ** fx.gamma
    # rounds half to even and saturates to 0..255, as np.clip(np.round(x), 0, 255) would
    if fx.noise_std > 0:
        return cv2.add(img, gaussian_noise(rng, fx.noise_std, img.shape), dtype=cv2.CV_8U)
    return cv2.add(img, 0.0, dtype=cv2.CV_8U)
