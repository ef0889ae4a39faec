"""``hbvs bench``: which simulations it times, its stable keys, its table."""

from __future__ import annotations

import pytest

from hbvs.studies import bench


def test_sim_speed_times_image_fidelity_with_both_front_ends(monkeypatch):
    seen = []

    def fake_simulate(config, out_dir, *, figures):
        seen.append((config.fidelity, config.vision.frontend, config.loop.duration_s))
        assert out_dir is None and not figures  # no log, no figures: the loop alone
        return {"iterations": 81}

    monkeypatch.setattr("hbvs.sim.run.simulate", fake_simulate)
    speed = bench.sim_speed(duration_s=8.0, mujoco=False)
    assert set(speed) == {"model", "points", "image", "image_tracking"}
    runs = dict(zip(speed, seen, strict=True))
    assert runs["image"][:2] == ("image", "features")  # SIFT on every frame
    assert runs["image_tracking"][:2] == ("image", "tracking")  # the default front end
    assert {r[2] for r in seen} == {8.0}
    assert all(v > 0 for v in speed.values())


def test_run_bench_keys_and_the_front_end_ratio(monkeypatch):
    lat = {k: {"median": 10.0, "p90": 12.0} for k in ("sift", "orb", "tracking", "baseline")}
    lat["tracking"] = {"median": 2.0, "p90": 3.0}
    monkeypatch.setattr(bench, "latency", lambda w, h, n: lat)
    speed = {"model": 8000.0, "points": 1000.0, "image": 4.0, "image_tracking": 40.0}
    monkeypatch.setattr(bench, "sim_speed", lambda mujoco: speed)
    res = bench.run_bench(n_frames=3, threads=1)
    assert set(res) == {"latency_ms", "ratios", "sim_steps_per_s", "frames", "threads"}
    assert set(res["latency_ms"]) == {"320x240", "640x480"}
    assert res["ratios"]["image_tracking_over_image"] == pytest.approx(10.0)
    assert res["ratios"]["640x480"]["sift_over_tracking"] == pytest.approx(5.0)
    text = bench.format_bench(res)
    assert "image 40.0 (tracking), 4.0 (features every frame; tracking 10.0x)" in text
    assert "MuJoCo world: not measured" in text  # the fake speeds have no MuJoCo keys


def test_sim_speed_times_the_mujoco_world_beside_the_others(monkeypatch):
    seen = []

    def fake_simulate(config, out_dir, *, figures):
        seen.append((config.world.engine, config.fidelity))
        return {"iterations": 81}

    monkeypatch.setattr("hbvs.sim.run.simulate", fake_simulate)
    monkeypatch.setattr(bench, "physics_speed", lambda: 50_000.0)
    speed = bench.sim_speed(duration_s=8.0, mujoco=True)
    assert {"mujoco_points", "mujoco_image", "mujoco_physics"} <= set(speed)
    assert ("mujoco", "image") in seen and ("mujoco", "points") in seen
    assert ("kinematic", "image") in seen
    res = {
        "latency_ms": {},
        "ratios": {"image_tracking_over_image": 1.0},
        "sim_steps_per_s": speed,
        "frames": 1,
        "threads": 1,
    }
    assert "physics 50000 steps/s" in bench.format_bench(res)
