"""No hbvs modules import each other in a circle; a sweep's row is a leaf of the studies."""

from __future__ import annotations

import grimp
import pytest


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    """hbvs's imports, those inside functions included (no cache written)."""
    return grimp.build_graph("hbvs", cache_dir=None)


def _cycles(graph: grimp.ImportGraph) -> list[str]:
    """One line per import that closes a circle: ``a -> b -> ... -> a``."""
    found = []
    for a in sorted(graph.modules):
        for b in sorted(graph.find_modules_directly_imported_by(a)):
            back = graph.find_shortest_chain(importer=b, imported=a)
            if back:
                found.append(" -> ".join((a, *back)))
    return found


def test_no_hbvs_modules_import_each_other_in_a_circle(graph):
    assert _cycles(graph) == []


def test_the_sweep_row_imports_no_other_studies_module(graph):
    studies = {m for m in graph.modules if m.startswith("hbvs.studies.")}
    assert "hbvs.studies.rows" in studies
    assert graph.find_modules_directly_imported_by("hbvs.studies.rows") & studies == set()
