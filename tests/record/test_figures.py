"""Figures are drawn from a run folder, and their data is the log's."""

from __future__ import annotations

import matplotlib.image as mpimg
import pytest

from hbvs.config import resolve_config
from hbvs.core.errors import InputError
from hbvs.record.figures import describe_skipped, draw_figures, make_figures
from hbvs.sim.run import simulate


@pytest.mark.slow
def test_figures_from_a_run(tmp_path):
    simulate(
        resolve_config(overrides={"fidelity": "model", "loop": {"rate_hz": 5}}),
        tmp_path,
        figures=False,
    )
    paths = make_figures(tmp_path)
    assert [p.name for p in paths] == ["outputs.png", "commands.png", "epipoles.png", "path.png"]
    for p in paths:
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img.std() > 0.01  # not blank


def test_empty_log_is_an_input_error(tmp_path):
    (tmp_path / "log.csv").write_text("step,t_s\n")
    with pytest.raises(InputError, match="no steps"):
        make_figures(tmp_path)


@pytest.mark.slow
def test_figures_of_a_damaged_log_use_its_valid_rows_and_name_the_rest(tmp_path):
    simulate(
        resolve_config(overrides={"fidelity": "model", "loop": {"rate_hz": 5}}),
        tmp_path,
        figures=False,
    )
    log = tmp_path / "log.csv"
    lines = log.read_bytes().split(b"\r\n")
    n = len([line for line in lines[1:] if line])
    lines[3] = lines[3][:25]  # a row cut short in the middle
    log.write_bytes(b"\r\n".join(lines)[:-60])  # and the last one cut too
    figures = draw_figures(tmp_path)
    assert [p.name for p in figures.paths] == [
        "outputs.png",
        "commands.png",
        "epipoles.png",
        "path.png",
    ]
    assert [line for line, _ in figures.skipped] == [4, n + 1]
    assert describe_skipped(figures.skipped).startswith(
        "left out 2 damaged rows of log.csv (line 4:"
    )
