"""hbvs sweep: the command, its outputs and one-line errors."""

from __future__ import annotations

import json
import math

import pytest

from hbvs.cli import main

from ..support import one_line_error

BASE = {"fidelity": "points", "loop": {"duration_s": 60}}


@pytest.mark.slow
def test_sweep_cli(tmp_path, capsys):
    code = main(
        [
            "sweep",
            "--samples",
            "2",
            "--controllers",
            "improved",
            "--duration",
            "60",
            "--workers",
            "1",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    assert s["controllers"]["fov_homing"]["runs"] == 2
    assert math.isfinite(s["controllers"]["fov_homing"]["final_position_m"]["median"])


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--grid", "3,3"], "NX,NZ,NPHI"),
        (["--controllers", "pid", "--samples", "2"], "unknown controller"),
        (["--controllers", "", "--samples", "2"], "an empty controller name"),
        (["--controllers", "polar,", "--samples", "2"], "an empty controller name"),
        ([], "--samples N"),
        (["--samples", "2", "--scheduler", "tcp://127.0.0.1:1"], "cannot reach the Dask scheduler"),
    ],
)
def test_sweep_cli_errors(tmp_path, capsys, args, match):
    try:
        code = main(["sweep", "--out", str(tmp_path / "o"), *args])
    except SystemExit as exc:
        code = exc.code
    assert code != 0
    assert match in one_line_error(capsys)


@pytest.mark.slow
def test_a_start_one_controller_cannot_begin_from_is_its_failed_row(tmp_path, capsys):
    """The room's starts face every way; the report's law cannot begin where the target is
    behind the camera (it does not search). Its rows say so, the sweep finishes, and
    fov_homing's rows are all there."""
    import csv

    argv = ["sweep", "--workspace", "room", "--samples", "8", "--fidelity", "model"]
    argv += ["--controllers", "seed,fov_homing", "--workers", "1", "--json"]
    code = main([*argv, "--out", str(tmp_path / "s")])
    assert code in (0, 3)
    summary = json.loads(capsys.readouterr().out)["controllers"]
    rows = list(csv.DictReader((tmp_path / "s" / "runs.csv").open()))
    seed = [r for r in rows if r["controller"] == "seed:homography"]
    assert len(seed) == 8 and len(rows) == 16
    never = [r for r in seed if r["stop_reason"] == "cannot start"]
    assert never and summary["seed:homography"]["could_not_start"] == len(never)
    assert all(r["success"] == "False" and "behind the camera" in r["message"] for r in never)
    assert summary["seed:homography"]["success_rate"] <= 1 - len(never) / 8
    assert summary["fov_homing"]["runs"] == 8 and summary["fov_homing"]["could_not_start"] == 0
