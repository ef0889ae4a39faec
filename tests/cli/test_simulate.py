"""The hbvs command and hbvs simulate: the default run, its outputs, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hbvs.cli import EXIT_NOT_REACHED, main

from ..support import one_line_error


@pytest.mark.slow
def test_simulate_default_writes_the_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--fidelity", "model", "--controller", "seed", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "target reached" in text and "case 1" in text
    for name in ("config.toml", "log.csv", "summary.json", "outputs.png", "path.png"):
        assert (out / name).is_file()


def test_simulate_json(tmp_path, capsys):
    code = main(
        [
            "simulate",
            "--fidelity",
            "model",
            "--out",
            str(tmp_path),
            "--json",
            "--no-figures",
            "--rate",
            "20",
        ]
    )
    s = json.loads(capsys.readouterr().out)
    assert code == 0
    for key in ("converged", "stop_reason", "case", "iterations", "sim_time_s"):
        assert key in s
    assert set(s["final_pose"]) == {"x_m", "z_m", "phi_deg"}
    assert set(s["final_error"]) == {"position_m", "heading_deg"}
    assert s["rate_hz"] == 20


def test_negative_start_values_and_not_reached_exit_status(tmp_path, capsys):
    code = main(
        [
            "simulate",
            "--fidelity",
            "model",
            "--controller",
            "seed",
            "--start",
            "-0.05,-0.50,-5",
            "--out",
            str(tmp_path),
            "--no-figures",
        ]
    )
    assert code == EXIT_NOT_REACHED  # mirrored case-2 start: the seed stops short
    assert "case 2" in capsys.readouterr().out


def test_start_at_target(tmp_path, capsys):
    args = ["simulate", "--fidelity", "model", "--start", "0,0,0", "--out", str(tmp_path)]
    assert main([*args, "--no-figures"]) == 0
    assert "already at the target" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--start", "abc"], "--start: expected three numbers"),
        (["--start", "0.1,-0.4"], "--start: expected three numbers"),
        (["--start", "0.1,-0.4,nan"], "--start: expected three numbers"),
        (["--rate", "0"], "must be positive"),
        (["--rate", "-2"], "must be positive"),
        (["--rate", "fast"], "expected a number"),
        (["--controller", "pid"], "invalid choice"),
        (["--delay", "-1"], "zero or more"),
        (["--frobnicate"], "unrecognized arguments"),
    ],
)
def test_bad_command_lines(tmp_path, capsys, args, match):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--fidelity", "model", "--out", str(tmp_path), *args])
    assert info.value.code == 2
    assert match in one_line_error(capsys)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (None, "config file not found"),
        ("[loop\nrate", "not valid TOML"),
        ("[loop]\nrate_hz = 0\n", "loop.rate_hz"),
        ("[camera]\nwidth = 'wide'\n", "camera.width"),
    ],
)
def test_bad_config_files(tmp_path, capsys, content, match):
    cfg = tmp_path / "c.toml"
    if content is not None:
        cfg.write_text(content)
    assert (
        main(
            ["simulate", "--config", str(cfg), "--out", str(tmp_path / "o"), "--fidelity", "model"]
        )
        == 1
    )
    assert match in one_line_error(capsys)


def test_unreadable_config(tmp_path, capsys):
    assert main(["simulate", "--config", str(tmp_path), "--out", str(tmp_path / "o")]) == 1
    assert "folder" in one_line_error(capsys)


def test_refuses_to_overwrite_a_run(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    assert main(["simulate", "--fidelity", "model", "--out", str(tmp_path), "--no-figures"]) == 1
    assert "--overwrite" in one_line_error(capsys)
    assert (
        main(
            [
                "simulate",
                "--fidelity",
                "model",
                "--out",
                str(tmp_path),
                "--no-figures",
                "--overwrite",
            ]
        )
        == 0
    )


@pytest.mark.slow
def test_console_entry_point_runs():
    res = subprocess.run(
        [sys.executable, "-m", "hbvs", "--version"], capture_output=True, text=True
    )
    assert res.returncode == 0 and res.stdout.startswith("hbvs ")


@pytest.mark.slow
def test_overwrite_replaces_the_runs_own_files_and_keeps_the_rest(tmp_path, capsys):
    args = ["simulate", "--fidelity", "model", "--out", str(tmp_path), "--rate", "5"]
    assert main(args) == 0
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "summary.json").write_text("{}")  # a stale summary is replaced, not kept
    assert main([*args, "--no-figures", "--overwrite"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["config.toml", "log.csv", "notes.txt", "summary.json"]  # old figures gone
    assert json.loads((tmp_path / "summary.json").read_text())["rate_hz"] == 5


def test_help_says_what_overwrite_does(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "take its lock" in text and "replace the run's own files" in text


def test_a_setup_failure_leaves_no_run_folder(tmp_path, capsys):
    out = tmp_path / "new" / "run"
    args = ["simulate", "--fidelity", "model", "--start", "0,0.6,0", "--out", str(out)]
    assert main(args) == 1
    assert "cannot see the wall" in one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_a_full_standard_output_is_one_line_and_keeps_the_run(tmp_path):
    """``> /dev/full``: the summary cannot be printed; one line says so, the run folder stays."""
    import os
    import subprocess
    import sys

    out = tmp_path / "run"
    argv = ["simulate", "--fidelity", "model", "--duration", "1", "--no-figures", "--out", str(out)]
    # standard output block-buffered, as a user's is (PYTHONUNBUFFERED=1 hid a failing final flush)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    with open("/dev/full", "w") as full:
        res = subprocess.run(
            [sys.executable, "-m", "hbvs", *argv],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
    assert res.returncode == 1, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0], lines
    assert (out / "summary.json").is_file() and (out / "log.csv").is_file()
