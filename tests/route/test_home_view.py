"""The last key's view for the homing: features matched in every frame, unless the
configuration asks for the tracking view; nothing without images."""

from __future__ import annotations

from types import SimpleNamespace

from hbvs.config import resolve_config
from hbvs.core.errors import InputError
from hbvs.core.geometry import Pose
from hbvs.route.home_view import home_view
from hbvs.route.sensor import ImageRegistrar
from hbvs.sim.arena import arena_scene
from hbvs.sim.build import build_camera
from hbvs.sim.render import Renderer
from hbvs.vision.estimator import Estimator


def _route(image, name="keys/key_001.png"):
    def image_of(key):
        if isinstance(image, Exception):
            raise image
        return image

    return SimpleNamespace(keys=[SimpleNamespace(image=name)], image_of=image_of)


def test_the_homing_view_is_the_features_front_end_on_the_last_key_image():
    config = resolve_config()
    camera = build_camera(config)
    key = Renderer(arena_scene(config.route.arena), camera).render(Pose(0.2, -0.7, 0.0))
    registrar = ImageRegistrar(camera, config.vision)
    view = home_view(_route(key), registrar)
    assert isinstance(view, Estimator) and view.target_image is key
    assert home_view(_route(key), registrar, "tracking") is None  # [route.follow] home_frontend
    assert home_view(_route(key, name=None), registrar) is None  # points fidelity: no images
    assert home_view(_route(InputError("gone")), registrar) is None
    assert home_view(_route(key), SimpleNamespace(params=config.vision)) is None  # not images
