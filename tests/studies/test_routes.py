"""The route study: every shape, fault and method a row; the summary by fault and method;
the figures; names checked before any work."""

from __future__ import annotations

import csv
import json

import pytest

from hbvs.cli import main
from hbvs.config import resolve_config
from hbvs.core.errors import ConfigError
from hbvs.studies.routes import ROUTE_FAULTS, parse_names, plan, run_study, without_keys

from ..support import one_line_error


@pytest.mark.slow
def test_a_small_study_writes_a_row_per_repeat_a_summary_and_figures(tmp_path):
    base = resolve_config(overrides={"fidelity": "points"}).model_dump(mode="json")
    summary = run_study(
        base,
        tmp_path,
        ["straight"],
        1,
        ["none", "missing1", "odometry"],
        ["hbvs", "odometry"],
        workers=1,
    )
    with (tmp_path / "runs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    assert {(r["fault"], r["method"]) for r in rows} == {
        (f, m) for f in ("none", "missing1", "odometry") for m in ("hbvs", "odometry")
    }
    groups = summary["groups"]
    assert groups["none/hbvs"]["completed"] == 1.0
    assert groups["none/odometry"]["cross_track_max_m"] < 0.001  # perfect wheels: exact
    # wheels that move 10% more than the odometry says: the blind replay overshoots the end
    assert groups["odometry/odometry"]["completed"] == 0.0
    assert groups["odometry/hbvs"]["completed"] == 1.0
    assert json.loads((tmp_path / "summary.json").read_text())["groups"] == groups
    assert (tmp_path / "route_straight.png").stat().st_size > 10_000
    route = json.loads((tmp_path / "routes" / "straight-s0-missing1" / "route.json").read_text())
    assert len(route["deleted_keys"]) == 1


def test_held_out_seeds_start_where_asked(tmp_path):
    """``--first-seed 5 --seeds 2``: routes of seeds 5 and 6 (each its own noise), and each
    repeat named by its route's seed."""
    teach, repeats = plan({"route": {}}, tmp_path, ["l", "s"], 2, ["none"], ["hbvs"], 5)
    assert [(t.config["route"]["shape"], t.config["random_seed"]) for t in teach] == [
        ("l", 5),
        ("l", 6),
        ("s", 5),
        ("s", 6),
    ]
    assert [t.folder for t in teach][:2] == [str(tmp_path / "routes" / f"l-s{k}") for k in (5, 6)]
    assert [r.seed for r in repeats()] == [5, 6, 5, 6]


def test_keys_are_deleted_from_the_middle_of_a_copy(tmp_path):
    folder = tmp_path / "r"
    folder.mkdir()
    keys = [{"index": i} for i in range(9)]
    (folder / "route.json").write_text(json.dumps({"keys": keys}))
    copy = without_keys(folder, tmp_path / "c", 3)
    doc = json.loads((copy / "route.json").read_text())
    assert [k["index"] for k in doc["keys"]] == [0, 1, 2, 6, 7, 8]
    assert doc["deleted_keys"] == [3, 4, 5]
    assert len(json.loads((folder / "route.json").read_text())["keys"]) == 9  # untouched


def test_names_are_checked_and_all_means_every_one():
    assert parse_names("all", tuple(ROUTE_FAULTS), "--faults") == list(ROUTE_FAULTS)
    with pytest.raises(ConfigError, match="--faults: rain; choose from none, brighter"):
        parse_names("none,rain", tuple(ROUTE_FAULTS), "--faults")
    with pytest.raises(ConfigError, match="--faults: an empty name in 'none,,kidnap'"):
        parse_names("none,,kidnap", tuple(ROUTE_FAULTS), "--faults")  # once taken as none,kidnap
    assert parse_names("kidnap,none,kidnap", tuple(ROUTE_FAULTS), "--faults") == ["kidnap", "none"]


def test_a_bad_name_on_the_command_line_is_one_line_before_any_work(tmp_path, capsys):
    assert main(["routes", "--shapes", "l,spiral", "--out", str(tmp_path / "s")]) == 2
    assert "--shapes: spiral; choose from straight, l, s, loop, eight" in one_line_error(capsys)
    assert not (tmp_path / "s").exists()
