"""The code stays ruff clean (lint and format), as the project's standards ask."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .support import ROOT


def _ruff() -> list[str]:
    try:
        import ruff  # noqa: F401
    except ImportError:
        pytest.fail("ruff is not installed: install the test extras (pip install '.[test]')")
    return [sys.executable, "-m", "ruff"]


@pytest.mark.parametrize("args", [["check"], ["format", "--check"]])
def test_ruff(args):
    targets = [
        str(ROOT / d) for d in ("src", "tests", "benchmarks", "examples") if (ROOT / d).is_dir()
    ]
    res = subprocess.run([*_ruff(), *args, *targets], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stdout + res.stderr


def test_python_version():
    assert sys.version_info >= (3, 11)
