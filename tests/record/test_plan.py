"""A run's output plan: every output checked once, alone and against the others, before
anything is created."""

from __future__ import annotations

import argparse
import os

import pytest

from hbvs.core.errors import ConfigError
from hbvs.record.plan import OutputPlan


def plan(ws, **outputs):
    args = argparse.Namespace(overwrite=False, **{k: ws / v for k, v in outputs.items()})
    return OutputPlan.of(args, inputs=[ws / "config.toml"], folders=[ws / "frames"])


@pytest.fixture
def ws(tmp_path):
    (tmp_path / "config.toml").write_text("")
    (tmp_path / "frames").mkdir()
    return tmp_path


def test_separate_outputs_pass_and_nothing_is_created(ws):
    before = sorted(os.listdir(ws))
    checked = plan(
        ws, out="run", record="rec", bag="bag", video="run/clip.mp4", rerun="run/run.rrd"
    ).check()
    assert checked.out == ws / "run" and checked.video == ws / "run" / "clip.mp4"
    assert [option for option, _, _ in checked.named()] == [
        "--out",
        "--record",
        "--bag",
        "--video",
        "--rerun",
    ]
    assert sorted(os.listdir(ws)) == before


@pytest.mark.parametrize(
    ("outputs", "match"),
    [
        ({"video": "v.mp4", "rerun": "v.mp4"}, "--rerun .*v.mp4 is also the --video output"),
        ({"record": "same", "bag": "same"}, "--bag .*same is also the --record output"),
        ({"out": "same", "record": "same"}, "--record .*same is also the --out output"),
        ({"out": "same", "bag": "same"}, "--bag .*same is also the --out output"),
        ({"record": "rec", "video": "rec/clip.mp4"}, "inside the --record folder"),
        ({"bag": "bag", "rerun": "bag/run.rrd"}, "inside the --bag folder"),
        ({"record": "rec", "out": "rec/run"}, "inside the --record folder"),
        ({"bag": "bag", "record": "bag/frames"}, "inside the --bag folder"),
        ({"out": "run", "rerun": "run/sub/run.rrd"}, "does not exist and the run makes only"),
        ({"out": "run", "video": "run/sub/clip.mp4"}, "does not exist and the run makes only"),
        ({"out": "frames/run"}, "inside the folder"),
        ({"record": "frames"}, "inside the folder"),
        ({"out": "config.toml"}, "not a folder"),
        ({"video": "config.toml"}, r"\.toml is not supported"),
    ],
)
def test_a_collision_is_one_line_before_any_work(ws, outputs, match):
    before = sorted(os.listdir(ws))
    with pytest.raises(ConfigError, match=match):
        plan(ws, **outputs).check()
    assert sorted(os.listdir(ws)) == before


def test_outputs_may_go_inside_the_run_folder_and_next_to_each_other(ws):
    (ws / "run" / "sub").mkdir(parents=True)
    outputs = {"out": "run", "record": "run/rec", "bag": "run/bag", "rerun": "run/sub/a.rrd"}
    args = argparse.Namespace(overwrite=True, **{k: ws / v for k, v in outputs.items()})
    OutputPlan.of(args).check()


def test_a_video_without_imageio_ffmpeg_is_refused_naming_the_extra(ws, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "imageio_ffmpeg" else real(n, *a)
    )
    with pytest.raises(ConfigError, match=r"hbvs\[video\]"):
        plan(ws, video="clip.mp4").check()


def test_overwrite_replaces_files_but_never_a_bag_or_frames(ws):
    (ws / "clip.mp4").write_bytes(b"old")
    (ws / "rec").mkdir()
    (ws / "rec" / "f.png").write_bytes(b"png")
    with pytest.raises(ConfigError, match="--overwrite"):
        plan(ws, video="clip.mp4").check()
    args = argparse.Namespace(overwrite=True, video=ws / "clip.mp4", record=ws / "rec")
    with pytest.raises(ConfigError, match=r"--record .* is not empty"):
        OutputPlan.of(args).check()
    args.record = None
    assert OutputPlan.of(args).check().overwrite
