"""Runs in the MuJoCo world: homing in image fidelity (a generated wall and a real photo),
the physics under the points fidelity, routes taught and repeated, and the CLI's world flags.
"""

from __future__ import annotations

import json

import pytest

from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.sim.run import simulate

from ..support import DATA, one_line_error


def _mujoco(**over):
    return resolve_config(overrides={"world": {"engine": "mujoco"}, **over})


@pytest.mark.slow
@pytest.mark.parametrize("texture", ["newspaper", str(DATA / "oxford_graffiti" / "img1.png")])
def test_default_simulate_homes_in_the_mujoco_world(texture):
    s = simulate(_mujoco(scene={"texture": texture}), None, figures=False).as_dict()
    assert s["world"] == "mujoco" and s["stop_reason"] == "converged"
    assert s["final_error"]["position_m"] < 1e-3
    assert s["final_error"]["heading_deg"] < 0.1


def test_the_physics_drives_the_points_fidelity_and_the_summary_shows_the_slip():
    drift = {}
    for mu in (1.0, 0.2):
        config = _mujoco(fidelity="points", world={"engine": "mujoco", "floor_friction": mu})
        s = simulate(config, None, figures=False).as_dict()
        assert s["world"] == "mujoco" and s["reached_target"], s["message"]
        drift[mu] = s["odometry_drift"]
    # the wheels' odometry against the body's true pose: a slippery floor puts them apart
    assert drift[0.2]["heading_deg"] > 0.5
    assert drift[0.2]["heading_deg"] > 5 * drift[1.0]["heading_deg"]
    kinematic = simulate(resolve_config(overrides={"fidelity": "points"}), None, figures=False)
    assert kinematic.as_dict()["odometry_drift"]["position_m"] < 1e-9  # moves as its odometry


def test_a_route_taught_and_repeated_in_the_mujoco_world(tmp_path, capsys):
    route, rep = tmp_path / "route", tmp_path / "repeat"
    common = ["--world", "mujoco", "--fidelity", "points", "--no-figures", "--json"]
    assert main(["teach", "--shape", "straight", "--out", str(route), *common]) == 0
    taught = json.loads(capsys.readouterr().out)
    assert taught["keys"] >= 2
    assert 'engine = "mujoco"' in (route / "config.toml").read_text()
    assert main(["repeat", str(route), "--out", str(rep), "--no-figures", "--json"]) == 0
    repeated = json.loads(capsys.readouterr().out)
    assert repeated["reached_target"]


def test_simulate_says_which_world(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", "--world", "mujoco", "--fidelity", "points", "--out", str(out)])
    assert code == 0
    assert "points fidelity, mujoco world" in capsys.readouterr().out
    assert 'engine = "mujoco"' in (out / "config.toml").read_text()


def test_without_mujoco_the_world_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    from hbvs.sim import gl

    gl.check_rendering.cache_clear()
    monkeypatch.setattr(gl, "mujoco_available", lambda: False)
    out = tmp_path / "run"
    try:
        code = main(["simulate", "--world", "mujoco", "--out", str(out)])
    finally:
        gl.check_rendering.cache_clear()
    assert code != 0
    assert "pip install 'hbvs[mujoco]'" in one_line_error(capsys)
    assert not out.exists()


def test_the_world_flags_are_for_simulation(tmp_path, capsys):
    route = tmp_path / "route"
    main(["teach", "--shape", "straight", "--fidelity", "points", "--out", str(route)])
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["repeat", str(route), "--robot", "dry-run", "--world", "mujoco"])
    assert exc.value.code == 2
    assert "--world is for simulation" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--floor-friction", "0"])
    assert exc.value.code == 2


def test_a_camera_too_large_for_the_mujoco_world_is_refused_at_once(tmp_path, capsys):
    config = tmp_path / "big.toml"
    config.write_text("[camera]\nwidth = 8192\nheight = 4096\n")
    out = tmp_path / "run"
    assert main(["simulate", "--world", "mujoco", "--config", str(config), "--out", str(out)]) == 1
    assert "camera.width: Input should be less than or equal to 4096" in one_line_error(capsys)
    assert not out.exists()
