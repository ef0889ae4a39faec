"""hbvs plot: figures redrawn from a run folder."""

from __future__ import annotations

import pytest

from hbvs.cli import main

from ..support import one_line_error


def test_plot_of_a_file_or_an_empty_folder_says_what_to_give(tmp_path, capsys):
    (tmp_path / "log.csv").write_text("t_s\n0\n")
    assert main(["plot", str(tmp_path / "log.csv")]) == 1
    said = one_line_error(capsys)
    assert "log.csv is not a folder: give the run folder that holds log.csv" in said
    (tmp_path / "empty").mkdir()
    assert main(["plot", str(tmp_path / "empty")]) == 1
    assert "no log.csv in" in one_line_error(capsys)


@pytest.mark.slow
def test_plot_redraws_figures(tmp_path, capsys):
    main(["simulate", "--fidelity", "model", "--out", str(tmp_path), "--no-figures"])
    capsys.readouterr()
    assert main(["plot", str(tmp_path)]) == 0
    assert (tmp_path / "outputs.png").is_file()
    assert main(["plot", str(tmp_path / "missing")]) == 1
    assert "does not exist" in one_line_error(capsys)


@pytest.mark.slow
def test_plot_draws_a_damaged_log_and_says_which_rows_it_left_out(tmp_path, capsys):
    main(["simulate", "--fidelity", "model", "--out", str(tmp_path), "--no-figures"])
    capsys.readouterr()
    log = tmp_path / "log.csv"
    data = log.read_bytes()
    log.write_bytes(data[: len(data) - 50])  # the last row cut, as a kill -9 can leave it
    rows = data.count(b"\n")
    assert main(["plot", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert len(captured.out.split()) == 4 and (tmp_path / "path.png").is_file()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and f"left out 1 damaged row of log.csv (line {rows}:" in lines[0]


def test_a_figure_that_is_a_link_is_replaced_not_written_through(tmp_path, capsys):
    # a user's file outside the run, linked from the run folder as path.png: before, plot wrote
    # the figure into it
    run = tmp_path / "run"
    main(["simulate", "--fidelity", "model", "--duration", "2", "--out", str(run), "--no-figures"])
    capsys.readouterr()
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"the user's own file")
    (run / "path.png").symlink_to(mine)
    assert main(["plot", str(run)]) == 0
    assert mine.read_bytes() == b"the user's own file"
    assert not (run / "path.png").is_symlink()
    assert (run / "path.png").read_bytes().startswith(b"\x89PNG")
