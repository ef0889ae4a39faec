"""Four ``hbvs simulate`` processes started together on one ``--out``: exactly one runs, the
other three refuse with one line, and the folder holds one valid run."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from hbvs.record.runlog import load_log

from .workspace import one_line

#: Each process imports hbvs, says it is ready, waits for the gate, then runs the command.
GATED = """
import os, sys, time
from hbvs.cli import main
open(sys.argv[1], "w").close()
while not os.path.exists(sys.argv[2]):
    time.sleep(0.002)
sys.exit(main(sys.argv[3:]))
"""


@pytest.mark.slow
def test_four_simulations_on_one_folder(tmp_path):
    out = tmp_path / "run"
    gate = tmp_path / "go"
    argv = ["simulate", "--fidelity", "model", "--rate", "1000", "--no-figures", "--out", str(out)]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", GATED, str(tmp_path / f"ready{k}"), str(gate), *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in range(4)
    ]
    deadline = time.monotonic() + 120
    while not all((tmp_path / f"ready{k}").exists() for k in range(4)):
        assert time.monotonic() < deadline, "the processes did not start"
        time.sleep(0.01)
    gate.touch()
    results = [(p.wait(timeout=300), *p.communicate()) for p in procs]
    ran = [r for r in results if r[0] in (0, 3)]
    refused = [r for r in results if r[0] == 1]
    assert len(ran) == 1 and len(refused) == 3, [(c, e[-300:]) for c, _, e in results]
    for _, stdout, stderr in refused:
        line = one_line(stderr)
        assert "in use by another run" in line or "is not empty" in line, line
        assert stdout == ""
    assert sorted(p.name for p in out.iterdir()) == ["config.toml", "log.csv", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    log = load_log(out / "log.csv")
    assert log.skipped == []
    assert log.columns["step"] == [str(k) for k in range(summary["iterations"])]
