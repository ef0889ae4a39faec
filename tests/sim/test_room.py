"""Homing from anywhere in the room: the room itself, search, recovery, and a wrong wall."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose
from hbvs.record.runlog import read_log
from hbvs.sim.build import build_camera, build_scene, make_wall
from hbvs.sim.render import Renderer
from hbvs.sim.room import room_planes, room_points
from hbvs.sim.run import simulate

ROOM = {"scene": {"room": {"enabled": True}}, "loop": {"duration_s": 150}}


def _sim(tmp_path, start, fidelity="points", **over):
    pose = dict(zip(("x_m", "z_m", "phi_deg"), start, strict=True))
    cfg = {**ROOM, "fidelity": fidelity, "start": pose}
    for key, value in over.items():
        cfg[key] = {**cfg.get(key, {}), **value}
    return simulate(resolve_config(overrides=cfg), tmp_path, figures=False)


def _ends_stopped(tmp_path):
    log = read_log(tmp_path / "log.csv")
    return float(log["v"][-1]) == 0.0 and float(log["w"][-1]) == 0.0


def test_the_room_surrounds_the_target_wall_with_other_textures():
    cfg = resolve_config(overrides=ROOM)
    wall = make_wall(cfg.scene)
    planes = room_planes(cfg.scene.room, wall)
    assert len(planes) == 4  # right, left, back, floor
    target = build_scene(cfg).wall.texture
    for plane in planes:
        assert not np.array_equal(plane.texture[:50, :50], target[:50, :50])
    # every surface's texture faces the inside of the room (it reads unmirrored from there)
    inside = np.array([0.0, 0.0, -0.3])
    for plane in planes:
        n = np.cross(plane.u, plane.v)
        assert float(n @ (plane.origin - inside)) > 0
    pts = room_points(cfg.scene.room, wall, 50, np.random.default_rng(0))
    assert pts.shape == (200, 3)
    assert np.all(np.abs(pts[:, 0]) <= 0.6 + 1e-12) and np.all(pts[:, 2] >= -1.2 - 1e-12)


def test_a_robot_facing_the_back_wall_sees_texture_not_the_background():
    cfg = resolve_config(overrides=ROOM)
    renderer = Renderer(build_scene(cfg).scene, build_camera(cfg))
    img = renderer.ideal(Pose.from_degrees(0.0, -0.5, 180.0))
    background = cfg.scene.background
    assert np.mean(img == background) < 0.3  # walls and floor fill most of the view
    assert img.std() > 20


def test_a_room_needs_a_wall_that_fits_it():
    cfg = resolve_config(
        overrides={**ROOM, "scene": {"room": {"enabled": True, "half_width_m": 0.3}}}
    )
    with pytest.raises(ConfigError, match="does not fit between the room's side walls"):
        build_scene(cfg)


@pytest.mark.parametrize(
    "start",
    [(0.1, -0.6, 180.0), (0.3, -0.5, -90.0), (-0.4, -0.9, 100.0)],
    ids=["facing the back wall", "facing the right wall", "facing the left wall"],
)
@pytest.mark.slow
def test_starts_facing_away_search_then_home(tmp_path, start):
    s = _sim(tmp_path, start)
    assert s["stop_reason"] == "converged" and s["reached_target"]
    assert s["searches"] >= 1 and s["search_time_s"] > 0
    assert s["final_error"]["position_m"] <= 1e-3 and s["final_error"]["heading_deg"] <= 0.15
    assert _ends_stopped(tmp_path)


@pytest.mark.slow
def test_a_kidnapped_robot_searches_again_and_homes(tmp_path):
    # carried 20 cm to the side and turned away: the target is out of view
    faults = {"kidnap_at_s": 3.0, "kidnap_move_m": (0.2, 0.0), "kidnap_turn_deg": 120.0}
    s = _sim(tmp_path, (0.12, -0.40, 20.0), faults=faults)
    assert s["stop_reason"] == "converged" and s["reached_target"]
    assert s["searches"] == 1
    log = read_log(tmp_path / "log.csv")
    x = np.array(log["x_m"], float)
    assert np.max(np.abs(np.diff(x))) > 0.15  # the jump is in the log
    assert _ends_stopped(tmp_path)


@pytest.mark.slow
def test_a_kidnap_that_keeps_the_target_in_view_needs_no_search(tmp_path):
    faults = {"kidnap_at_s": 3.0, "kidnap_move_m": (0.2, 0.0), "kidnap_turn_deg": 60.0}
    s = _sim(tmp_path, (0.12, -0.40, 20.0), faults=faults)
    assert s["stop_reason"] == "converged" and s["reached_target"]
    assert s["searches"] == 0
    x = np.array(read_log(tmp_path / "log.csv")["x_m"], float)
    assert np.max(np.abs(np.diff(x))) > 0.15  # the kidnap happened, mid-run


@pytest.mark.slow
def test_an_occluder_for_two_seconds_is_recovered_from(tmp_path):
    faults = {"occluder": (0.0, 0.0, 1.0, 1.0), "occluder_from_s": 2.0, "occluder_until_s": 4.0}
    s = _sim(tmp_path, (0.12, -0.40, 20.0), faults=faults, scene={"room": {"enabled": False}})
    assert s["stop_reason"] == "converged" and s["reached_target"]
    blind = [v == "0" for v in read_log(tmp_path / "log.csv")["valid"]]
    assert sum(blind) >= 19  # two seconds blind, at 10 Hz: held, then searched


@pytest.mark.slow
def test_a_room_without_the_target_never_finds_it(tmp_path):
    """The target image is of another page than any wall shows: search, never home, stop."""
    target = tmp_path / "target.png"
    cfg = resolve_config(overrides={**ROOM, "fidelity": "image"})

    renderer = Renderer(build_scene(cfg).scene, build_camera(cfg))
    cv2.imwrite(str(target), renderer.render(Pose(0.0, 0.0, 0.0)))
    s = _sim(
        tmp_path,
        (0.0, -0.4, 90.0),
        fidelity="image",
        scene={"texture_seed": 7, "target_image": str(target), "room": {"enabled": True}},
        controller={"search": {"max_turns": 1.0}},
    )
    assert s["stop_reason"] == "target lost" and not s["reached_target"]
    assert "target not found" in s["message"] and s["searches"] == 1
    assert s["search_turns"] == pytest.approx(1.0, abs=0.05)
    assert _ends_stopped(tmp_path)
