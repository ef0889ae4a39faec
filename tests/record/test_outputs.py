"""Output paths are checked before any work: never an input, never inside a folder being read,
of a kind the writer makes, in a folder that can be written; nothing is created by the checks."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hbvs.core.errors import ConfigError
from hbvs.record.outputs import (
    IMAGE_OUT_SUFFIXES,
    check_not_input,
    folder_entries,
    output_file,
    output_folder,
    writable_folder,
)


@pytest.fixture
def ws(tmp_path):
    (tmp_path / "in.png").write_bytes(b"png")
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "f0.png").write_bytes(b"png")
    return tmp_path


def test_an_ordinary_new_file_passes_and_nothing_is_created(ws):
    before = sorted(os.listdir(ws))
    assert output_file(ws / "out.png", "--draw", IMAGE_OUT_SUFFIXES, inputs=[ws / "in.png"])
    assert output_folder(ws / "new" / "run", "--out", inputs=[ws / "in.png"])
    assert sorted(os.listdir(ws)) == before


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("in.png", "is an input"),
        ("link.png", "is an input"),  # a hard link to the input
        ("sym.png", "is an input"),  # a symbolic link to it
        ("frames/new.png", "inside the folder"),
        ("out.gif2", "not supported"),
        ("frames", "is a folder: give a file name ending"),
        ("noext", "give a file name ending .png"),
        ("dir.png", "is a folder"),
        ("nowhere/out.png", "does not exist"),
    ],
)
def test_bad_output_files(ws, name, match):
    os.link(ws / "in.png", ws / "link.png")
    os.symlink("in.png", ws / "sym.png")
    (ws / "dir.png").mkdir()
    with pytest.raises(ConfigError, match=match):
        output_file(
            ws / name, "--draw", IMAGE_OUT_SUFFIXES, inputs=[ws / "in.png"], folders=[ws / "frames"]
        )


def test_an_unwritable_folder_is_found_by_trying():
    assert not writable_folder(Path("/proc"))
    with pytest.raises(ConfigError, match="not writable"):
        output_file("/proc/out.png", "--draw", IMAGE_OUT_SUFFIXES)


def test_a_file_may_go_into_the_run_folder_the_command_creates(ws):
    run = ws / "run"
    with pytest.raises(ConfigError, match="does not exist"):
        output_file(run / "v.mp4", "--video", (".mp4",))
    assert output_file(run / "v.mp4", "--video", (".mp4",), created=[run])


def test_empty_paths(ws):
    for fn in (
        lambda: output_file("", "--draw", IMAGE_OUT_SUFFIXES),
        lambda: output_folder(" ", "--out"),
    ):
        with pytest.raises(ConfigError, match="empty path"):
            fn()


def test_folders(ws):
    (ws / "keep").mkdir()
    (ws / "keep" / "notes.txt").write_text("x")
    (ws / "empty").mkdir()
    (ws / "empty" / ".hbvs-lock").write_text("")  # hbvs's own files do not count
    assert folder_entries(ws / "empty") == []
    assert output_folder(ws / "empty", "--out") == ws / "empty"
    with pytest.raises(ConfigError, match="not empty: choose another folder or add --overwrite"):
        output_folder(ws / "keep", "--out")
    with pytest.raises(ConfigError, match=r"not empty: choose another folder \(a new or empty"):
        output_folder(ws / "keep", "--record")
    assert output_folder(ws / "keep", "--out", reuse=True)
    with pytest.raises(ConfigError, match="holds the input"):
        output_folder(ws / "keep", "--out", reuse=True, inputs=[ws / "keep" / "notes.txt"])
    with pytest.raises(ConfigError, match="not a folder"):
        output_folder(ws / "in.png", "--out")
    with pytest.raises(ConfigError, match="is a file"):
        output_folder(ws / "in.png" / "run", "--out")
    with pytest.raises(ConfigError, match="inside the folder"):
        output_folder(ws / "frames", "--out", reuse=True, folders=[ws / "frames"])


def test_check_not_input_ignores_missing_entries(ws):
    check_not_input(ws / "out.png", "--draw", [None, "", ws / "in.png"], [None])
