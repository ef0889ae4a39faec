"""Sweeps: start sampling, variants, local and Dask execution."""

from __future__ import annotations

import json

import pytest

from hbvs.config import resolve_config
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose
from hbvs.studies.sweep import (
    Workspace,
    central_half_in_view,
    execute,
    make_tasks,
    parse_variants,
    sample_starts,
)
from hbvs.studies.sweep_report import write_outputs

BASE = {"fidelity": "points", "loop": {"duration_s": 60}}


@pytest.fixture(scope="module")
def small_tasks():
    cfg = resolve_config(overrides=BASE)
    starts = sample_starts(cfg, Workspace(), samples=3, seed=1)
    return make_tasks(BASE, parse_variants(["fov_homing", "seed"], ["homography"]), starts, 2)


def test_start_filter_and_sampling():
    cfg = resolve_config(overrides=BASE)
    assert central_half_in_view(cfg, Pose.from_degrees(0.12, -0.40, 20))
    assert not central_half_in_view(cfg, Pose.from_degrees(-0.25, -0.8, 30))
    starts = sample_starts(cfg, Workspace(), samples=25, seed=3)
    assert len(starts) == 25 and all(central_half_in_view(cfg, p) for p in starts)
    assert starts == sample_starts(cfg, Workspace(), samples=25, seed=3)
    grid = sample_starts(cfg, Workspace(), grid=(3, 3, 3))
    assert 0 < len(grid) <= 27
    assert all(-0.25 <= p.x <= 0.25 and -0.8 <= p.z <= -0.2 for p in grid)


def test_variants():
    names = [v.name for v in parse_variants(["improved", "seed"], ["homography", "rig"])]
    assert names == ["fov_homing", "seed:homography", "seed:rig"]
    rig = parse_variants(["seed"], ["rig"])[0]
    assert rig.overrides["scene"] == {"rig": True}
    with pytest.raises(ConfigError, match="unknown controller"):
        parse_variants(["pid"], ["homography"])


@pytest.mark.slow
def test_local_sweep_writes_rows_summary_and_maps(tmp_path, small_tasks):
    seen = []
    rows = execute(small_tasks, workers=2, on_result=seen.append)
    assert len(rows) == len(seen) == 12
    summary = write_outputs(tmp_path, rows, {"runs": len(rows)})
    fh = summary["controllers"]["fov_homing"]
    assert fh["runs"] == 6 and fh["success_rate"] == 1.0
    assert set(fh) == {
        "runs",
        "success_rate",
        "final_position_m",
        "final_heading_deg",
        "time_s",
        "limit_s",
        "time_ratio",
        "path_m",
        "turn_rad",
        "steps_out_of_view",
        "target_lost",
        "could_not_start",
        "errors",
        "searched",
        "search_time_s",
    }
    assert fh["searched"] == 0  # the default workspace starts with the target in view
    assert (tmp_path / "runs.csv").read_text().count("\n") == 13
    assert sorted(summary["maps"]) == ["map_fov_homing.png", "map_seed_homography.png"]
    assert json.loads((tmp_path / "summary.json").read_text())["sweep"]["runs"] == 12


@pytest.mark.slow
def test_dask_cluster_gives_the_same_rows(small_tasks):
    from dask.distributed import LocalCluster

    tasks = small_tasks[:4]
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = execute(tasks, scheduler=cluster.scheduler_address)
    local = execute(tasks, workers=1)
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in remote]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time_s"} for r in local]


@pytest.mark.parametrize(
    ("sends", "words"),
    [(b"\xff" * 64, "not Dask's protocol"), (b"", "no handshake within 0.5 s")],
    ids=["garbage", "silent"],
)
def test_a_scheduler_port_that_is_not_dask_is_one_line_at_once(sends, words):
    """A peer that sends garbage (Dask would try to allocate what it says) or nothing (Dask
    would wait for ever) is refused before the sweep starts."""
    import socket
    import threading

    from hbvs.studies.sweep_run import _check_reachable

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    done = threading.Event()

    def serve():
        conn, _ = server.accept()
        conn.sendall(sends)
        done.wait(5.0)
        conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        with pytest.raises(ConfigError, match=words) as err:
            _check_reachable(address, answer_s=0.5)
        assert "is not a Dask scheduler" in str(err.value)
    finally:
        done.set()
        thread.join(5.0)
        server.close()


def _interrupt_after(n: int):
    """An ``on_result`` that presses Ctrl-C once ``n`` rows have arrived."""
    seen = []

    def on_result(row):
        seen.append(row)
        if len(seen) == n:
            raise KeyboardInterrupt

    return on_result


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_an_interrupted_sweep_stops_its_workers_and_keeps_the_rows_done(small_tasks, workers):
    import multiprocessing

    from hbvs.studies.sweep import SweepInterrupted

    with pytest.raises(SweepInterrupted) as err:
        execute(small_tasks, workers=workers, on_result=_interrupt_after(2))
    exc = err.value
    assert isinstance(exc, KeyboardInterrupt) and exc.signum == 2
    assert exc.planned == len(small_tasks) and 2 <= len(exc.rows) < len(small_tasks)
    order = [(t.variant, t.x_m, t.seed) for t in small_tasks]
    got = [order.index((r["controller"], r["x_m"], r["seed"])) for r in exc.rows]
    assert got == sorted(got)  # in task order
    assert multiprocessing.active_children() == []  # no worker left behind


@pytest.mark.slow
def test_an_interrupted_run_sweep_writes_and_summarises_what_it_did(tmp_path, small_tasks):
    from hbvs.studies.sweep import SweepInterrupted, run_sweep

    with pytest.raises(SweepInterrupted) as err:
        run_sweep(small_tasks, tmp_path, workers=1, on_result=_interrupt_after(3))
    assert str(tmp_path) in str(err.value) and "3 of 12 runs done" in str(err.value)
    info = json.loads((tmp_path / "summary.json").read_text())["sweep"]
    assert info["interrupted"] == "SIGINT" and info["runs"] == 3 and info["runs_planned"] == 12
    assert (tmp_path / "runs.csv").read_text().count("\n") == 4


def _quick_or_stuck(task):
    """A stand-in run: a row at once for noise seed 0, for ever (as a run that hangs) otherwise."""
    import time

    if task.seed != 0:
        time.sleep(3600)
    return {"controller": task.variant, "x_m": task.x_m, "seed": task.seed}


def test_an_interrupt_kills_workers_stuck_in_a_run(small_tasks, monkeypatch):
    """Ctrl-C while a worker is stuck: its process is killed rather than waited for."""
    import multiprocessing
    import threading

    import hbvs.studies.sweep_run as sweep_run
    from hbvs.studies.sweep import SweepInterrupted

    monkeypatch.setattr(sweep_run, "run_task", _quick_or_stuck)  # the forked workers see it
    outcome = []

    def sweep():
        try:
            execute(small_tasks, workers=2, on_result=_interrupt_after(2))
        except SweepInterrupted as exc:
            outcome.append(exc)

    t = threading.Thread(target=sweep, daemon=True)
    t.start()
    t.join(timeout=60.0)
    assert not t.is_alive(), "the sweep waited for its stuck workers"
    assert len(outcome[0].rows) == 2
    assert multiprocessing.active_children() == []


def test_a_sweep_interrupted_before_any_run_still_says_so(tmp_path, small_tasks):
    from hbvs.studies.sweep import SweepInterrupted, run_sweep

    def interrupt_at_once(task):
        raise KeyboardInterrupt

    import hbvs.studies.sweep_run as sweep_run

    real = sweep_run.run_task
    sweep_run.run_task = interrupt_at_once
    try:
        with pytest.raises(SweepInterrupted):
            run_sweep(small_tasks, tmp_path, workers=1)
    finally:
        sweep_run.run_task = real
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["sweep"]["runs"] == 0 and summary["controllers"] == {}
    assert (tmp_path / "runs.csv").read_text().startswith("controller,")


def test_a_run_that_raises_is_a_row_that_says_so(small_tasks, monkeypatch):
    from hbvs.sim import run as sim_run
    from hbvs.studies.sweep_run import run_task

    def broken(*args, **kwargs):
        raise RuntimeError("a bug in one run")

    monkeypatch.setattr(sim_run, "simulate", broken)
    row = run_task(small_tasks[0])
    assert row["stop_reason"] == "error" and row["success"] is False
    assert row["message"] == "RuntimeError: a bug in one run"
    assert row["time_s"] == 0.0 and row["final_position_m"] > 0  # it stayed at its start


def test_controllers_named_twice_or_by_alias_run_once_and_nmpc_needs_casadi(monkeypatch):
    import importlib.util

    names = [v.name for v in parse_variants(["fov_homing", "improved", "polar", "polar"], [])]
    assert names == ["fov_homing", "polar"]
    true = parse_variants(["polar_true"], [], true_depth_m=0.7)[0]
    assert true.overrides["controller"]["polar"]["wall_distance_estimate_m"] == 0.7
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n: None if n == "casadi" else real(n))
    with pytest.raises(ConfigError, match=r'pip install "hbvs\[nmpc\]"'):
        parse_variants(["fov_homing", "nmpc"], [])
