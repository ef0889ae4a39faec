"""The seed controller in closed loop, model fidelity: convergence, the report's starts,
reproducibility, timing and the stop paths."""

from __future__ import annotations

import json

import pytest

from hbvs.config import resolve_config
from hbvs.core.errors import ConfigError
from hbvs.record.runlog import read_log
from hbvs.sim.run import simulate

from ..support import log_without_timings


def _run(tmp_path=None, **overrides):
    """A model-fidelity run of the seed controller (the report's law)."""
    overrides.setdefault("fidelity", "model")
    overrides["controller"] = {"name": "seed", **overrides.get("controller", {})}
    return simulate(resolve_config(overrides=overrides), tmp_path, figures=False)


def test_default_start_converges_to_within_a_millimetre(tmp_path):
    s = _run(tmp_path)
    assert s["converged"] and s["reached_target"]
    assert s["stop_reason"] == "converged"
    assert s["case"] == 1
    assert s["final_error"]["position_m"] <= 1e-3
    assert s["final_error"]["heading_deg"] <= 0.1
    log = read_log(tmp_path / "log.csv")
    assert len(log["step"]) == s["iterations"]
    # the outputs track their references all the way
    for name, tol in (("h13", 2.5), ("h33", 2e-3)):
        pairs = zip(log[name], log[f"{name}_ref"], strict=True)
        err = [abs(float(a) - float(b)) for a, b in pairs if a and b]
        assert max(err) < tol, name
    # until the psi guard takes over (|p|/d < 0.06) h13 is on its psi-based reference
    guard = [float(t) for t, g in zip(log["t_s"], log["psi_guard"], strict=True) if g == "1"]
    assert 20 < guard[0] < 30
    early = [
        abs(float(a) - float(b))
        for a, b, t in zip(log["h13"], log["h13_ref"], log["t_s"], strict=True)
        if a and b and float(t) < guard[0]
    ]
    assert max(early) < 0.5


def test_psi_guard_zero_is_the_reports_reference():
    faithful = _run(controller={"seed": {"psi_guard_distance": 0.0}})
    assert faithful["reached_target"]
    assert faithful["final_error"]["position_m"] <= 1e-3


@pytest.mark.parametrize(
    ("start", "case"),
    [("0.05,-0.45,10", 1), ("0.05,-0.30,20", 1)],
)
def test_report_case_1_experiment_starts_reach_the_target(start, case):
    x, z, phi = (float(v) for v in start.split(","))
    s = _run(start={"x_m": x, "z_m": z, "phi_deg": phi})
    assert s["case"] == case
    assert s["reached_target"], s


def test_case_2_start_does_not_reach_the_target():
    """The report's own finding, pinned: with exact epipoles the case-2 trajectory stops short.

    The stop rule fires (h13 = 0, h33 = 1 is reached), but h13 = 0 and h33 = 1 do not imply the
    target pose: the -2/3 h13(0) intermediate point assumes h13 = 0 where e_CX = 0, which is
    false except on the target's axis. The robot ends several centimetres and degrees away.
    """
    s = _run(start={"x_m": 0.05, "z_m": -0.50, "phi_deg": 5})
    assert s["case"] == 2
    assert s["stop_reason"] == "converged"
    assert not s["reached_target"]
    assert 0.03 < s["final_error"]["position_m"] < 0.12
    assert 3.0 < s["final_error"]["heading_deg"] < 15.0


def test_one_hertz_with_the_report_gains_is_unstable():
    """k13 = 4 at 1 Hz gives k T = 4 > 2: the sampled loop diverges (the wheels saturate)."""
    s = _run(loop={"rate_hz": 1.0, "delay_samples": 1, "duration_s": 60})
    assert not s["reached_target"]
    assert s["stop_reason"] in ("time limit", "target lost")


@pytest.mark.slow
def test_same_seed_same_run_and_other_seed_other_run(tmp_path):
    noise = {"homography_px": 0.5, "epipole_px": 2.0}
    a = _run(tmp_path / "a", noise=noise, random_seed=7)
    b = _run(tmp_path / "b", noise=noise, random_seed=7)
    c = _run(tmp_path / "c", noise=noise, random_seed=8)
    log_a = log_without_timings(tmp_path / "a" / "log.csv")
    assert log_a == log_without_timings(tmp_path / "b" / "log.csv")
    assert log_a != log_without_timings(tmp_path / "c" / "log.csv")
    assert a["final_pose"] == b["final_pose"] != c["final_pose"]


def test_delay_holds_the_robot_for_the_first_samples(tmp_path):
    _run(tmp_path, loop={"delay_samples": 3})
    log = read_log(tmp_path / "log.csv")
    assert [float(v) for v in log["v"][:3]] == [0.0, 0.0, 0.0]
    assert float(log["v_cmd"][0]) != 0.0
    assert float(log["v"][3]) == float(log["v_cmd"][0])


def test_wrong_wall_estimate_still_converges():
    s = _run(controller={"seed": {"wall_distance_estimate_m": 0.7}})
    assert s["reached_target"]


def test_time_limit_ends_the_run():
    s = _run(loop={"duration_s": 5.0})
    assert s["stop_reason"] == "time limit"
    assert s["sim_time_s"] == pytest.approx(5.0)
    assert not s["converged"]


def test_start_at_target_ends_at_once(tmp_path):
    s = _run(tmp_path, start={"x_m": 0.0, "z_m": 0.0, "phi_deg": 0.0})
    assert s["stop_reason"] == "at target"
    assert s["iterations"] == 1
    assert "already at the target" in s["message"]
    assert json.loads((tmp_path / "summary.json").read_text())["stop_reason"] == "at target"


def test_start_that_cannot_see_the_wall_is_refused():
    with pytest.raises(ConfigError, match="cannot see the wall"):
        _run(start={"x_m": 0.0, "z_m": -0.4, "phi_deg": 180.0})


@pytest.mark.slow
def test_run_folder_contents(tmp_path):
    cfg = resolve_config(overrides={"fidelity": "model", "controller": {"name": "seed"}})
    s = simulate(cfg, tmp_path, figures=True)
    for name in (
        "config.toml",
        "log.csv",
        "summary.json",
        "outputs.png",
        "commands.png",
        "epipoles.png",
        "path.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    assert sorted(s["figures"]) == ["commands.png", "epipoles.png", "outputs.png", "path.png"]
    # the saved config reproduces the run
    again = simulate(resolve_config(tmp_path / "config.toml"), None, figures=False)
    assert again["final_pose"] == s["final_pose"]


class _Recorder:
    """An observer that records what it was told, or cannot start."""

    def __init__(self, fails: bool) -> None:
        self.fails, self.started, self.closed = fails, False, False

    def start(self, run) -> None:
        if self.fails:
            raise RuntimeError("cannot record")
        self.started = True

    def step(self, view) -> None:
        pass

    def close(self) -> None:
        self.closed = True


def test_an_observer_that_cannot_start_leaves_no_other_one_open(tmp_path):
    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 1.0}})
    first, second = _Recorder(fails=False), _Recorder(fails=True)
    with pytest.raises(RuntimeError, match="cannot record"):
        simulate(cfg, tmp_path / "run", figures=False, observers=[first, second])
    assert first.started and first.closed and second.closed
