"""TOML files: bounded size and nesting, one-line errors, never a hang on a pipe."""

from __future__ import annotations

import os

import pytest

from hbvs.core.errors import ConfigError
from hbvs.core.tomlio import MAX_TOML_BYTES, MAX_TOML_DEPTH, nesting_depth, read_toml


def _toml(tmp_path, text: str):
    f = tmp_path / "c.toml"
    f.write_text(text, encoding="utf-8")
    return f


def test_nesting_depth():
    assert nesting_depth(1) == 0
    assert nesting_depth({"a": {"b": [1, [2]]}}) == 4
    deep: list = []
    for _ in range(100):
        deep = [deep]
    assert nesting_depth(deep) == MAX_TOML_DEPTH + 1  # counting stops just past the limit


def test_reads_the_deepest_table_the_configuration_needs(tmp_path):
    data = read_toml(_toml(tmp_path, "[vision]\nmask = [[0, 0, 10, 10]]\n[a.b.c]\nx = 1\n"))
    assert data["vision"]["mask"] == [[0, 0, 10, 10]] and data["a"]["b"]["c"]["x"] == 1


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[" + ".".join(f"t{k}" for k in range(MAX_TOML_DEPTH + 1)) + "]\nx = 1\n", "deeper"),
        ("x = " + "[" * 5000 + "]" * 5000 + "\n", "too deeply"),
        ("# " + "x" * MAX_TOML_BYTES + "\n", "larger than 256 KB"),
    ],
)
def test_refuses_deep_or_huge_files(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match) as info:
        read_toml(_toml(tmp_path, text))
    assert "\n" not in str(info.value)
    assert "number too long" not in str(info.value)  # once wrapped as one (a ValueError too)


def test_a_pipe_or_a_device_is_refused_at_once(tmp_path):
    fifo = tmp_path / "c.toml"
    os.mkfifo(fifo)
    for path in (fifo, "/dev/zero"):
        with pytest.raises(ConfigError, match="not a regular file") as info:
            read_toml(path)
        assert str(info.value).startswith("config path") and "number" not in str(info.value)


def test_empty_path_is_refused():
    with pytest.raises(ConfigError, match="empty"):
        read_toml("")
