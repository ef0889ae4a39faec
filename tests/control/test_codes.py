"""Telemetry codes: each phase and search mode has a number of its own, written down."""

from __future__ import annotations

import math

import pytest

from hbvs.control.base import CodeTable
from hbvs.control.fov_homing import PHASE_CODES, Phase
from hbvs.control.search import MODE_CODES, Mode


def test_the_phase_codes_are_the_logged_numbers():
    # logs already written hold these numbers: they must not change
    assert {p.value: PHASE_CODES.code(p) for p in Phase} == {
        "approach": 0.0,
        "reverse": 1.0,
        "settle": 2.0,
        "turn": 3.0,
        "drive": 4.0,
        "done": 5.0,
    }
    assert {m.value: MODE_CODES.code(m) for m in Mode} == {
        "homing": 0.0,
        "waiting": 1.0,
        "searching": 2.0,
        "confirming": 3.0,
    }


@pytest.mark.parametrize("table", [PHASE_CODES, MODE_CODES])
def test_a_code_decodes_to_its_member_and_nothing_else_decodes(table):
    members = list(type(table.member(0.0)))
    assert all(table.member(table.code(m)) is m for m in members)
    for code in (None, math.nan, math.inf, -1.0, 2.5, float(len(members))):
        assert table.member(code) is None


def test_a_table_gives_every_member_a_code_of_its_own():
    with pytest.raises(ValueError, match="every member"):
        CodeTable({Phase.APPROACH: 0, Phase.REVERSE: 1})
    with pytest.raises(ValueError, match="every member"):
        CodeTable({p: 0 for p in Phase})
