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
