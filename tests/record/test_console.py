"""What a run shows on the terminal: the live status line and the progress bar."""

from __future__ import annotations

import io

from hbvs.config import resolve_config
from hbvs.control.base import Command, Status
from hbvs.core.measurement import Measurement
from hbvs.record.console import ProgressBar, StatusLine
from hbvs.runtime.step import Step
from hbvs.sim.run import simulate


def _step(k: int, t: float, command: Command) -> Step:
    return Step(k, t, Measurement.invalid(t, "-"), command, (0.0, 0.0), (0.0, 0.0))


def test_the_status_line_shows_the_mean_rate_so_far_and_ends_its_line():
    out = io.StringIO()
    line = StatusLine(out)
    line.step(_step(0, 0.0, Command(0.0, 0.0, Status.RUNNING, "")))
    line.step(_step(20, 10.0, Command(0.02, -0.1, Status.RUNNING, "approach")))
    line.close()
    first, second = out.getvalue().split("\r")[1:]
    assert "- Hz" in first
    assert "  2.0 Hz" in second and "v +0.020 m/s" in second and "w -0.100 rad/s" in second
    assert second.endswith("\n") and out.getvalue().count("\n") == 1


def test_a_status_line_that_showed_nothing_prints_nothing():
    out = io.StringIO()
    StatusLine(out).close()
    assert out.getvalue() == ""


def test_the_progress_bar_ticks_once_a_step(capsys):
    bar = ProgressBar("simulate (model)")
    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 1.0}})
    s = simulate(cfg, None, figures=False, observers=[bar])
    assert bar._bar.n == s.iterations > 0
    assert "simulate (model)" in capsys.readouterr().err
