"""House rules a machine can check: ruff clean, layers kept, small modules, consistent metadata."""

from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from .support import ROOT

SRC = ROOT / "src" / "hbvs"


def _tool(module: str) -> list[str]:
    try:
        __import__(module)
    except ImportError:
        pytest.fail(f"{module} is not installed: install the test extras (pip install '.[test]')")
    return [sys.executable, "-m", module]


@pytest.mark.slow
@pytest.mark.parametrize("args", [["check"], ["format", "--check"]])
def test_ruff(args):
    targets = [
        str(ROOT / d) for d in ("src", "tests", "benchmarks", "examples") if (ROOT / d).is_dir()
    ]
    res = subprocess.run(
        [*_tool("ruff"), *args, *targets], capture_output=True, text=True, cwd=ROOT
    )
    assert res.returncode == 0, res.stdout + res.stderr


def _lint_imports(package_parent: Path, config: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(package_parent)}
    cmd = [sys.executable, "-c", "from importlinter.cli import lint_imports_command as c; c()"]
    return subprocess.run(
        [*cmd, "--config", str(config), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=package_parent,
        env=env,
    )


def test_layers_are_kept():
    _tool("importlinter")
    res = _lint_imports(ROOT / "src", ROOT / "pyproject.toml")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "3 kept, 0 broken" in res.stdout


@pytest.mark.parametrize(
    ("module", "imports"),
    [
        ("core/errors.py", "hbvs.cli"),
        ("vision/features.py", "hbvs.sim.world"),
        ("runtime/watchdog.py", "hbvs.record.runfolder"),  # a lower layer: the layers say so
        ("runtime/loop.py", "hbvs.record.bag"),  # the loop imports no recorder
        ("runtime/pace.py", "rerun"),  # nor a recorder's library
        ("sim/run.py", "hbvs.control.fov_homing"),  # a named controller outside control
        ("record/figures.py", "hbvs.control.seed"),
    ],
)
def test_a_broken_rule_breaks_the_contract(tmp_path, module, imports):
    """The contracts are not vacuous: copy the package, add an import that breaks one."""
    _tool("importlinter")
    shutil.copytree(SRC, tmp_path / "hbvs", ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path / "hbvs" / module
    target.write_text(target.read_text() + f"\nimport {imports}  # noqa\n")
    res = _lint_imports(tmp_path, ROOT / "pyproject.toml")
    assert res.returncode != 0
    assert "BROKEN" in res.stdout and imports in res.stdout


def test_modules_and_functions_stay_small():
    """No module over 400 lines; no function over 80 lines (the house rule)."""
    too_long = []
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        name = path.relative_to(SRC)
        if (n := len(text.splitlines())) > 400:
            too_long.append(f"{name}: {n} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                if length > 80:
                    too_long.append(f"{name}:{node.lineno} {node.name}: {length} lines")
    assert not too_long, too_long


def test_python_version_is_stated_once_everywhere():
    """requires-python, the classifiers and ruff's target name the same oldest Python."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    oldest = re.fullmatch(r">=\s*3\.(\d+)", meta["project"]["requires-python"])
    assert oldest, meta["project"]["requires-python"]
    minor = int(oldest.group(1))
    assert meta["tool"]["ruff"]["target-version"] == f"py3{minor}"
    listed = [
        int(c.rsplit(".", 1)[1])
        for c in meta["project"]["classifiers"]
        if re.fullmatch(r"Programming Language :: Python :: 3\.\d+", c)
    ]
    assert listed and min(listed) == minor
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "pytest" in ci
