"""Teach and repeat in the simulated arena, closed loop: the repeat holds the taught path and
homes at the last key; from a start off the route; a route that crosses itself; bad routes."""

from __future__ import annotations

import json
import math
import shutil

import pytest

from hbvs.config import resolve_config
from hbvs.core.errors import ConfigError, HbvsWarning, InputError
from hbvs.core.geometry import Pose
from hbvs.record.runlog import read_log
from hbvs.route.folder import read_route
from hbvs.route.geometry import path_lengths, project_on_path
from hbvs.sim.routes import repeat, teach


def true_cross_track(run, route):
    """The true pose's distance from the taught true path at each step of a repeat, m."""
    taught = taught_path(route)
    log = read_log(run / "log.csv")
    s, place, out = path_lengths(taught), 0.0, []
    for x, z in zip(log["x_m"], log["z_m"], strict=True):
        place, cross, _ = project_on_path(
            taught, s, (float(x), float(z)), place - 0.05, place + 0.3
        )
        out.append(cross)
    return out


def taught_path(route):
    return read_route(route, images=False).path_truth[:, :2]


def _config(fidelity="points", shape="l", **more):
    return resolve_config(overrides={"fidelity": fidelity, "route": {"shape": shape}, **more})


class Taught(dict):
    """Routes taught in points fidelity, by shape, each taught when first asked for."""

    def __init__(self, factory):
        super().__init__()
        self.factory = factory

    def __missing__(self, shape):
        folder = self.factory.mktemp(f"route-{shape}")
        assert teach(_config(shape=shape), folder, figures=False).converged
        self[shape] = folder
        return folder


@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    return Taught(tmp_path_factory)


@pytest.mark.parametrize("shape", ["l", pytest.param("eight", marks=pytest.mark.slow)])
def test_a_repeat_holds_the_taught_path_and_homes_at_the_last_key(taught, tmp_path, shape):
    s = repeat(_config(shape=shape), taught[shape], tmp_path, figures=False)
    st = s.state
    assert s["reached_target"] and s.stop_reason == "converged"
    assert st["cross_track_rmse_m"] < 0.01 and st["cross_track_max_m"] < 0.03
    # points fidelity is the noisier (0.5 px on sparse points, 10% wrong matches): over seeds
    # 0-5 of the l, 0.3-0.9 mm and 0.01-0.16 deg at the last key
    assert s["final_error"]["position_m"] < 0.001 and s["final_error"]["heading_deg"] < 0.25
    assert st["key_switches"] == st["keys"] - 1 and st["relocalisations"] == 0
    # the log holds the true pose in the arena's frame: it starts where the teaching did
    log = read_log(tmp_path / "log.csv")
    taught_log = read_log(taught[shape] / "log.csv")
    assert (log["x_m"][0], log["z_m"][0]) == (taught_log["x_m"][0], taught_log["z_m"][0])


def test_the_taught_route_folder_holds_keys_planes_and_the_true_path(taught):
    doc = json.loads((taught["l"] / "route.json").read_text())
    assert doc["source"] == {"kind": "simulation", "shape": "l", "fidelity": "points"}
    assert len(doc["keys"]) >= 8 and all(k["planes"] for k in doc["keys"])
    assert doc["length_m"] == pytest.approx(0.5 + 0.1 * math.pi + 0.4, abs=0.02)
    assert (taught["l"] / "camera.yaml").is_file() and (taught["l"] / "config.toml").is_file()


def test_from_a_start_10_cm_off_the_route_it_joins_it_and_completes(taught, tmp_path):
    offset = Pose(0.1, 0.05, math.radians(-10))
    s = repeat(_config(), taught["l"], tmp_path, figures=False, start_offset=offset)
    assert s["reached_target"]
    assert s.state["cross_track_max_m"] > 0.05  # it started off the path ...
    cross = true_cross_track(tmp_path, taught["l"])
    assert max(abs(c) for c in cross[80:]) < 0.02  # ... and rejoined it within 8 s


def test_a_kidnap_mid_route_is_rejoined(taught, tmp_path):
    kidnap = {"faults": {"kidnap_at_s": 8.0, "kidnap_move_m": [0.05, 0.0], "kidnap_turn_deg": 15}}
    s = repeat(_config(**kidnap), taught["l"], tmp_path, figures=False)
    assert s["reached_target"]


@pytest.mark.parametrize("deleted", [1, 3])
def test_a_route_with_keys_deleted_is_still_followed(taught, tmp_path, deleted):
    route = tmp_path / "route"
    shutil.copytree(taught["l"], route)
    doc = json.loads((route / "route.json").read_text())
    del doc["keys"][4 : 4 + deleted]
    (route / "route.json").write_text(json.dumps(doc))
    s = repeat(_config(), route, tmp_path / "run", figures=False)
    assert s["reached_target"] and s.state["keys"] == len(doc["keys"])
    assert s.state["cross_track_max_m"] < 0.03


def test_a_route_from_another_camera_or_a_model_fidelity_repeat_is_refused(taught, tmp_path):
    with pytest.raises(InputError, match="taught with another camera"):
        repeat(_config(camera={"width": 320}), taught["l"], tmp_path / "a", figures=False)
    with pytest.raises(ConfigError, match="not model"):
        repeat(_config(fidelity="model"), taught["l"], tmp_path / "b", figures=False)
    with pytest.raises(InputError, match="no key images: repeat it with --fidelity points"):
        repeat(_config(fidelity="image"), taught["l"], tmp_path / "c", figures=False)
    with pytest.raises(ConfigError, match="outside the arena"):
        repeat(_config(), taught["l"], tmp_path / "d", figures=False, start_offset=Pose(5, 0, 0))


@pytest.mark.slow
def test_image_fidelity_teach_and_repeat_of_an_l(tmp_path):
    config = _config(fidelity="image")
    assert teach(config, tmp_path / "route", figures=False).converged
    keys = sorted((tmp_path / "route" / "keys").glob("key_*.png"))
    assert len(keys) >= 8
    s = repeat(config, tmp_path / "route", tmp_path / "run", figures=False)
    assert s["reached_target"]
    assert s.state["cross_track_rmse_m"] < 0.01 and s.state["cross_track_max_m"] < 0.03
    assert s["final_error"]["position_m"] < 0.001 and s["final_error"]["heading_deg"] < 0.1
    # a corrupt key image is left out with a warning, and the route still repeats
    keys[3].write_bytes(b"not an image")
    with pytest.warns(HbvsWarning, match="key 3 left out"):
        s = repeat(config, tmp_path / "route", tmp_path / "run2", figures=False)
    assert s["reached_target"]


@pytest.mark.slow
def test_the_loop_homes_at_its_last_key_on_features_not_on_tracked_corners(tmp_path):
    """The loop's last key, in the arena's corner, sees the front wall, the right wall and the
    floor. Seed 1 ended 4.1 mm and 0.14 deg from it while its estimate said 0.2 mm: the
    tracking front end's corners on the floor pulled the wall's homography. Homing on the last
    key's features matched in every frame, it ends within 1 mm and 0.1 deg."""
    from hbvs.route.folder import read_route
    from hbvs.route.home_view import home_view
    from hbvs.route.sensor import ImageRegistrar
    from hbvs.vision.estimator import Estimator

    config = _config(fidelity="image", shape="loop", random_seed=1)
    assert teach(config, tmp_path / "route", figures=False).converged
    route = read_route(tmp_path / "route")
    assert isinstance(home_view(route, ImageRegistrar(route.camera, config.vision)), Estimator)
    s = repeat(config, tmp_path / "route", tmp_path / "run", figures=False)
    assert s["reached_target"]
    assert s["final_error"]["position_m"] < 0.001 and s["final_error"]["heading_deg"] < 0.1
