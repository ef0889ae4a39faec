"""Run folders: created exclusively, locked for the run, reused only with overwrite (which
replaces the run's own files), and removed again when a command fails before its first step."""

from __future__ import annotations

import json

import pytest

from hbvs.core.errors import ConfigError
from hbvs.record.runfolder import (
    LOCK_NAME,
    claim_run_dir,
    open_run_folder,
)


def test_a_claimed_folder_is_refused_to_a_second_run_while_the_first_holds_it(tmp_path):
    out = tmp_path / "run"
    first = claim_run_dir(out, "simulate", False)
    assert (out / LOCK_NAME).read_text().strip().isdigit()  # the holder's process id
    for overwrite in (False, True):  # even an empty folder, even with --overwrite
        with pytest.raises(ConfigError, match="in use by another run"):
            claim_run_dir(out, "simulate", overwrite)
    first.release()
    assert not (out / LOCK_NAME).exists()
    second = claim_run_dir(out, "simulate", False)  # still empty: free to take
    second.release()


def test_a_folder_with_files_needs_overwrite_which_replaces_only_the_run_files(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("config.toml", "log.csv", "summary.json", "path.png", "map_seed.png"):
        (out / name).write_text("old")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not empty"):
        claim_run_dir(out, "simulate", False)
    with claim_run_dir(out, "simulate", True):  # a sweep's map is not the simulation's
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "map_seed.png", "notes.txt"]
    assert sorted(p.name for p in out.iterdir()) == ["map_seed.png", "notes.txt"]
    (out / "runs.csv").write_text("old")
    (out / "config.toml").write_text("mine")
    with claim_run_dir(out, "sweep", True):  # and a simulation's config is not the sweep's
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, "config.toml", "notes.txt"]


def test_only_teaching_may_write_over_a_route(tmp_path):
    out = tmp_path / "route"
    (out / "keys").mkdir(parents=True)
    for name in ("route.json", "camera.yaml", "config.toml", "route.png", "keys/key_000.png"):
        (out / name).write_text("route")
    for command in ("repeat", "simulate", "sweep"):
        with pytest.raises(ConfigError, match=r"holds a route \(route\.json\)"):
            claim_run_dir(out, command, True)
        assert (out / "route.json").is_file() and (out / "config.toml").is_file()
    with claim_run_dir(out, "teach", True):
        assert sorted(p.name for p in out.rglob("*")) == [LOCK_NAME, "keys"]


def test_a_failure_before_the_first_step_leaves_nothing(tmp_path):
    out = tmp_path / "a" / "b" / "run"
    with pytest.raises(RuntimeError), claim_run_dir(out, "simulate", False):
        open_run_folder(out, "x = 1\n", ()).close()  # config.toml and a log with no rows
        raise RuntimeError("the setup failed")
    assert list(tmp_path.iterdir()) == []  # the folders the claim made are gone too


def test_a_failure_after_steps_keeps_the_log(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), claim_run_dir(out, "simulate", False):
        (out / "log.csv").write_text("step,t_s\n0,0.0\n")
        raise RuntimeError("the run failed")
    assert sorted(p.name for p in out.iterdir()) == ["log.csv"]


def test_an_existing_empty_folder_is_kept_on_failure(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    with pytest.raises(RuntimeError), claim_run_dir(out, "simulate", False):
        (out / "config.toml").write_text("")
        raise RuntimeError("x")
    assert out.is_dir() and list(out.iterdir()) == []
    with pytest.raises(RuntimeError), claim_run_dir(out, "simulate", False):
        (out / "config.toml").write_text("")
        (out / "summary.json").write_text(json.dumps({}))
        raise RuntimeError("a summary was written: the run is kept")
    assert sorted(p.name for p in out.iterdir()) == ["config.toml", "summary.json"]


def test_default_folders_are_fresh_and_a_claim_holds_the_lock_for_its_lifetime(tmp_path):
    a = claim_run_dir(None, "sweep", False, root=tmp_path)
    b = claim_run_dir(None, "sweep", False, root=tmp_path)
    assert a.path != b.path and a.path.parent == b.path.parent == tmp_path
    a.release()
    b.release()
    with claim_run_dir(tmp_path / "held", "run", False) as held:
        with pytest.raises(ConfigError, match="in use"):
            claim_run_dir(held.path, "run", True)
    claim_run_dir(held.path, "run", True).release()  # given up on leaving the context


def test_the_run_folder_may_not_hold_or_be_an_input(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    with pytest.raises(ConfigError, match="inside the folder"):
        claim_run_dir(frames / "run", "replay", False, folders=[frames])
    assert list(frames.iterdir()) == []
