"""Constants the tests share (the conventions page's check setup, data locations)."""

from __future__ import annotations

from pathlib import Path

#: The project root (the folder holding pyproject.toml).
ROOT = Path(__file__).resolve().parents[1]
#: Real images with ground truth that ship with the tests (origins in ``tests/data/README.md``).
DATA = ROOT / "tests" / "data"

#: The conventions page: alpha = 500 px, principal point at the origin, wall 0.5 m ahead.
ALPHA = 500.0
WALL_D = 0.5
NZ_OVER_DPI = -1.0 / WALL_D


def one_line_error(capsys) -> str:
    """The single line a failing command printed on stderr (and no traceback)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def hbvs_warnings(recorded) -> list:
    """The :class:`~hbvs.core.errors.HbvsWarning` s among warnings ``pytest.warns`` recorded:
    it records every warning of the process in its block, and a ResourceWarning of an earlier
    test's garbage, or one from another thread, may land there.
    """
    from hbvs.core.errors import HbvsWarning

    return [w for w in recorded if issubclass(w.category, HbvsWarning)]


def log_without_timings(path) -> list[list[str]]:
    """A run log's rows without the ``ms_*`` timing columns (which vary run to run)."""
    import csv

    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if not name.startswith("ms_")]
    return [[row[i] for i in keep] for row in rows]
