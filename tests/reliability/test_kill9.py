"""A run killed with SIGKILL mid-way leaves a log that ``hbvs plot`` draws; a row cut in half is
left out and named."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from hbvs.cli import main
from hbvs.record.runlog import load_log

from .workspace import one_line


@pytest.mark.slow
def test_plot_after_kill_9(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["simulate", "--fidelity", "model", "--rate", "1000", "--no-figures", "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "hbvs", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    log = out / "log.csv"
    deadline = time.monotonic() + 120
    while not (log.is_file() and log.stat().st_size > 100_000):
        assert proc.poll() is None, "the run ended before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=30) == -signal.SIGKILL
    assert not (out / "summary.json").exists()  # it really was killed mid-run
    rows = len(load_log(log).columns["step"])
    assert rows > 100

    assert main(["plot", str(out)]) == 0
    for name in ("outputs.png", "commands.png", "epipoles.png", "path.png"):
        assert (out / name).stat().st_size > 10_000
    capsys.readouterr()

    data = log.read_bytes().rstrip(b"\r\n")  # now cut the last row in half, as a crash can
    log.write_bytes(data[: data.rfind(b"\n") + 40])
    assert main(["plot", str(out)]) == 0
    line = one_line(capsys.readouterr().err)
    assert "left out 1 damaged row of log.csv" in line and f"line {rows + 1}" in line
    assert len(load_log(log).columns["step"]) == rows - 1
