"""The renderer: its images against a float reference of the same planes, its noise and rounding."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.geometry import Pose
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects, gaussian_noise, plane_view
from hbvs.sim.scene import Scene, TexturedPlane, newspaper_texture

from ..scenes import CAMERA, two_plane_renderer, wall_renderer


def reference_ideal(renderer: Renderer, pose: Pose) -> np.ndarray:
    """Every plane in view warped in float32 over the full image, a coverage-weighted "over"
    of the premultiplied colour, and the per-pixel test of which side of the camera each ray
    meets the plane on, for every plane: slow, and no shortcut of the renderer's."""
    cam = renderer.camera
    size = (cam.width, cam.height)
    canvas = np.full((cam.height, cam.width), float(renderer.scene.background), np.float32)
    u = np.arange(cam.width, dtype=np.float64)
    v = np.arange(cam.height, dtype=np.float64)[:, None]
    for view in renderer.views(pose):
        tex = view.plane.level(view.level).astype(np.float32)
        colour = cv2.warpPerspective(tex, view.H, size, flags=cv2.INTER_LINEAR, borderValue=0)
        cover = cv2.warpPerspective(
            np.ones_like(tex), view.H, size, flags=cv2.INTER_LINEAR, borderValue=0
        )
        Hinv = np.linalg.inv(view.H)
        front = (Hinv[2, 0] * u + Hinv[2, 1] * v + Hinv[2, 2]) > 0
        canvas = canvas * (1 - cover * front) + colour * front
    return canvas


@pytest.fixture(scope="module")
def room_renderer():
    cfg = resolve_config(overrides={"scene": {"room": {"enabled": True}}})
    return Renderer(build_scene(cfg).scene, build_camera(cfg))


@pytest.fixture(scope="module")
def slanted_renderer():
    """A plane neither upright nor level, passing close by the camera: from some poses part
    of it lies behind the camera, on the far side of a slanted horizon."""
    u = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    v = np.array([-0.5, 1.0, 0.5])
    v = v - (v @ u) * u
    v /= np.linalg.norm(v)
    tex = newspaper_texture(1600, 1600, seed=3)
    plane = TexturedPlane(tex, 800.0, np.array([-1.2, -0.9, -0.6]), u, v)
    return Renderer(Scene((plane,)), CAMERA)


def _poses(n: int, seed: int) -> list[Pose]:
    rng = np.random.default_rng(seed)
    fixed = [Pose.from_degrees(0.12, -0.4, 20), Pose(0.0, 0.0, 0.0), Pose.from_degrees(0, -0.9, 0)]
    return fixed + [
        Pose.from_degrees(rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 0.3), rng.uniform(-180, 180))
        for _ in range(n)
    ]


@pytest.mark.parametrize("scene", ["wall", "two planes", "room", "slanted"])
def test_images_match_a_float_reference_to_a_grey_level_and_a_half(
    scene, room_renderer, slanted_renderer
):
    """Within a grey level and a half of the reference at every pixel (8-bit colour and
    coverage at the edges), edges of planes and planes partly behind the camera included."""
    renderer = {
        "wall": wall_renderer(),
        "two planes": two_plane_renderer(),
        "room": room_renderer,
        "slanted": slanted_renderer,
    }
    r = renderer[scene]
    poses = _poses(12, seed=1)
    if scene == "slanted":  # views where rays meet the plane's part behind the camera
        poses = [Pose.from_degrees(*p) for p in ((-0.58, 0.376, 148.6), (-0.447, 0.271, -79.2))]
    partly_behind = 0
    for pose in poses:
        views = r.views(pose)
        partly_behind += sum(not v.in_front for v in views)
        err = np.abs(r.ideal(pose) - reference_ideal(r, pose))
        assert err.max() < 1.5, (scene, pose, float(err.max()))
    if scene in ("room", "slanted"):
        assert partly_behind > 0  # planes partly behind the camera were drawn


def test_a_plane_behind_the_camera_is_not_drawn():
    r = wall_renderer()
    behind = Pose.from_degrees(0.0, -0.3, 180.0)
    assert plane_view(r.scene.planes[0], CAMERA, behind) is None
    assert np.all(r.ideal(behind) == r.scene.background)


def test_the_wall_seen_whole_is_drawn_in_front_with_its_box():
    r = wall_renderer()
    far = Pose.from_degrees(0.0, -1.5, 0.0)  # the whole wall in view, background around it
    view = plane_view(r.scene.planes[0], CAMERA, far)
    assert view.in_front and view.level >= 1
    x0, y0, x1, y1 = view.box
    assert 0 < x0 < x1 < CAMERA.width and 0 < y0 < y1 < CAMERA.height
    img = r.ideal(far)
    outside = np.ones(img.shape, bool)
    outside[y0:y1, x0:x1] = False
    assert np.all(img[outside] == r.scene.background)  # nothing drawn beyond the box
    assert np.any(img[y0:y1, x0:x1] != r.scene.background)


def test_noise_is_gaussian_seeded_and_bounded():
    shape = (480, 640)
    a = gaussian_noise(np.random.default_rng(7), 2.0, shape)
    assert a.shape == shape and a.dtype == np.float32
    assert abs(float(a.mean())) < 0.02 and float(a.std()) == pytest.approx(2.0, rel=0.01)
    # the share beyond one and two standard deviations is the normal distribution's
    assert np.mean(np.abs(a) > 2.0) == pytest.approx(0.3173, abs=0.005)
    assert np.mean(np.abs(a) > 4.0) == pytest.approx(0.0455, abs=0.002)
    assert np.abs(a).max() < 2.0 * 4.4  # tails end at the outermost quantile
    assert np.array_equal(a, gaussian_noise(np.random.default_rng(7), 2.0, shape))
    assert not np.array_equal(a, gaussian_noise(np.random.default_rng(8), 2.0, shape))


def test_render_rounds_and_saturates_the_noisy_image():
    r = Renderer(wall_renderer().scene, CAMERA, SensorEffects(noise_std=40.0, gain=1.3))
    pose = Pose.from_degrees(0.05, -0.3, 5.0)
    img = r.render(pose, rng=np.random.default_rng(3))
    noisy = r.ideal(pose) * 1.3 + gaussian_noise(np.random.default_rng(3), 40.0, img.shape)
    assert np.array_equal(img, np.clip(np.round(noisy), 0, 255).astype(np.uint8))
    assert (img == 0).any() and (img == 255).any()  # both ends saturated


def test_same_generator_same_image():
    r = wall_renderer()
    pose = Pose.from_degrees(0.05, -0.3, 5.0)
    a = r.render(pose, rng=np.random.default_rng(11))
    assert np.array_equal(a, r.render(pose, rng=np.random.default_rng(11)))
    assert not np.array_equal(a, r.render(pose, rng=np.random.default_rng(12)))
