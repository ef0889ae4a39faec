"""The examples and benchmarks import only what the package has (no test runs them whole)."""

from __future__ import annotations

import ast
import importlib

import pytest

from .support import ROOT

SCRIPTS = sorted(
    p for d in ("examples", "benchmarks") for p in (ROOT / d).glob("*.py") if p.is_file()
)


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_every_hbvs_name_a_script_imports_exists(script):
    missing = []
    for node in ast.walk(ast.parse(script.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hbvs"):
            try:
                module = importlib.import_module(node.module)
            except ImportError:
                missing.append(node.module)
                continue
            missing += [
                f"{node.module}.{a.name}" for a in node.names if not hasattr(module, a.name)
            ]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("hbvs"):
                    try:
                        importlib.import_module(alias.name)
                    except ImportError:
                        missing.append(alias.name)
    assert not missing, f"{script.name} imports what hbvs does not have: {missing}"
