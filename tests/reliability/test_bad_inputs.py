"""Every bad input of ``cases.py``: its exit status, one line on stderr and no traceback,
every file of the workspace byte-identical afterwards, and nothing new written (no summary,
no half-made run folder, no image)."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import subprocess
import sys

import pytest

from hbvs.cli import main

from .cases import ALL, Case
from .workspace import build_template, changes, one_line, snapshot


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    return build_template(tmp_path_factory.mktemp("template") / "ws")


@pytest.fixture
def workspace(template, tmp_path, monkeypatch):
    ws = tmp_path / "ws"
    shutil.copytree(template, ws, symlinks=True)
    monkeypatch.chdir(ws)
    monkeypatch.setattr("hbvs.sources.camera.OPEN_TIMEOUT_S", 0.5)  # a pipe nobody writes to
    yield ws
    for p in ws.rglob("*"):  # let an open() blocked on a pipe return, so its thread ends
        if stat.S_ISFIFO(p.lstat().st_mode):
            try:
                os.close(os.open(p, os.O_WRONLY | os.O_NONBLOCK))
            except OSError as exc:
                assert exc.errno == errno.ENXIO  # nobody was reading


def test_the_suite_is_large_and_its_cases_distinct():
    assert len(ALL) >= 170
    assert len({c.id for c in ALL}) == len(ALL)
    assert len({(*c.argv, c.id if c.setup else "") for c in ALL}) == len(ALL)


@pytest.mark.parametrize("case", ALL, ids=[c.id for c in ALL])
def test_bad_input(case: Case, workspace, capsys):
    if case.setup is not None:
        case.setup(workspace)
    before = snapshot(workspace)
    try:
        code = main(list(case.argv))
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == case.code, line
    assert case.match in line, line
    assert changes(before, snapshot(workspace)) == []


@pytest.mark.slow
def test_run_with_a_robot_that_cannot_be_opened_leaves_no_run_folder(template, tmp_path):
    """The run folder is claimed before the robot is opened; the process removes it at exit."""
    ws = tmp_path / "ws"
    shutil.copytree(template, ws, symlinks=True)
    before = snapshot(ws)
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "hbvs",
            "run",
            "--camera",
            "frames",
            "--robot",
            "epuck:/dev/none",
            "--target",
            "target.png",
            "--calibration",
            "camera.yaml",
            "--out",
            "out",
        ],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 1
    assert "/dev/none" in one_line(res.stderr)
    assert changes(before, snapshot(ws)) == []
