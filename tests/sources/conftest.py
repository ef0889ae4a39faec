"""Fixtures of the source tests."""

from __future__ import annotations

import pytest

from hbvs.sources.bag import BagSource


@pytest.fixture
def open_bag():
    """``BagSource(...)``, closed when the test ends: a bag left open is a ResourceWarning
    whenever the garbage collector finds it, which may be inside another test's
    ``pytest.warns`` (CI once counted two such in a block that expected one warning).
    """
    opened: list[BagSource] = []

    def open_(*args, **kwargs) -> BagSource:
        source = BagSource(*args, **kwargs)
        opened.append(source)
        return source

    yield open_
    for source in opened:
        source.close()
