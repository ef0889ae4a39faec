"""``--rerun FILE.rrd`` on simulate, replay and run: the file read back with Rerun's reader."""

from __future__ import annotations

import importlib.metadata
import json

import pytest

from hbvs.cli import EXIT_NOT_REACHED, main
from hbvs.record import rerun_log

from ..record.test_rerun_log import EVERY_STEP, ONCE, read_recording, steps_of
from ..support import one_line_error

#: A small camera keeps image fidelity quick.
SMALL = "[camera]\nwidth = 320\nheight = 240\n"
#: What a run on real images has no ground truth for.
TRUTH = ("map/true/path", "map/true/pose")


def _simulate(tmp_path, capsys, *extra):
    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL)
    argv = ["simulate", "--config", str(cfg), "--no-figures", "--json", *extra]
    code = main(argv)
    captured = capsys.readouterr()
    return code, json.loads(captured.out)


def _check(rec, n, images, truth=True):
    """Every per-step entity has one frame a step; the static ones have none."""
    for entity in EVERY_STEP:
        if entity in TRUTH and not truth:
            assert entity not in rec
            continue
        assert steps_of(rec, entity) == list(range(n)), entity
    for entity in ONCE:
        assert rec[entity]["static"] and not rec[entity]["rows"], entity
    if images:
        assert steps_of(rec, "camera/image") == list(range(n))
        assert rec["target/image"]["static"] and not rec["target/image"]["rows"]
    else:
        assert "camera/image" not in rec and "target/image" not in rec
    assert steps_of(rec, "status")[0] == 0


@pytest.mark.slow
def test_simulate_in_image_fidelity_writes_every_step_to_the_file(tmp_path, capsys):
    path = tmp_path / "run.rrd"
    code, s = _simulate(
        tmp_path, capsys, "--duration", "0.3", "--rerun", str(path), "--out", str(tmp_path / "o")
    )
    assert code == EXIT_NOT_REACHED and s["iterations"] == 4
    _check(read_recording(path), 4, images=True)


def test_simulate_in_points_fidelity_writes_everything_but_images(tmp_path, capsys):
    path = tmp_path / "points.rrd"
    code, s = _simulate(
        tmp_path,
        capsys,
        "--fidelity",
        "points",
        "--controller",
        "seed",
        "--duration",
        "2",
        "--rerun",
        str(path),
        "--out",
        str(tmp_path / "o"),
    )
    n = s["iterations"]
    assert code == EXIT_NOT_REACHED and n == 21
    rec = read_recording(path)
    _check(rec, n, images=False)
    assert len(steps_of(rec, "h13/reference")) >= n - 1  # the seed law's references


@pytest.fixture
def recorded(tmp_path, capsys):
    """Frames, target and calibration of a short simulated run (``simulate --record``)."""
    rec = tmp_path / "rec"
    code, _ = _simulate(
        tmp_path, capsys, "--duration", "0.5", "--record", str(rec), "--out", str(tmp_path / "s")
    )
    assert code == EXIT_NOT_REACHED
    return rec, ["--target", str(rec / "target.png"), "--calibration", str(rec / "camera.yaml")]


@pytest.mark.slow
def test_replay_and_run_write_the_file_without_ground_truth(tmp_path, capsys, recorded):
    rec, files = recorded
    small = str(tmp_path / "small.toml")
    replay = tmp_path / "replay.rrd"
    where = ["--out", str(tmp_path / "r"), "--rerun", str(replay)]
    code = main(["replay", str(rec / "frames"), *files, "--config", small, "--json", *where])
    s = json.loads(capsys.readouterr().out)
    assert code == EXIT_NOT_REACHED and s["stop_reason"] == "end of frames"
    _check(read_recording(replay), s["iterations"], images=True, truth=False)
    assert s["iterations"] == 6
    live = tmp_path / "run.rrd"
    where = ["--out", str(tmp_path / "live"), "--rerun", str(live)]
    camera = ["--camera", str(rec / "frames"), "--robot", "dry-run"]
    code = main(["run", *camera, *files, "--config", small, "--json", *where])
    s = json.loads(capsys.readouterr().out)
    assert s["stop_reason"] == "end of frames" and s["iterations"] == 6
    _check(read_recording(live), 6, images=True, truth=False)


def test_a_missing_rerun_sdk_is_one_line_naming_the_extra(tmp_path, capsys, monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(rerun_log.importlib.metadata, "version", missing)
    out = tmp_path / "o"
    argv = ["simulate", "--fidelity", "model", "--rerun", str(tmp_path / "a.rrd")]
    assert main([*argv, "--out", str(out)]) == 1
    line = one_line_error(capsys)
    assert line.startswith("hbvs simulate: error: --rerun needs rerun-sdk")
    assert "pip install 'hbvs[rerun]'" in line
    assert not out.exists() and not (tmp_path / "a.rrd").exists()  # refused before any work


def test_an_existing_recording_is_replaced_only_with_overwrite(tmp_path, capsys):
    path = tmp_path / "keep.rrd"
    path.write_bytes(b"an earlier recording")
    out = tmp_path / "o"
    argv = ["simulate", "--fidelity", "model", "--duration", "1", "--rerun", str(path)]
    assert main([*argv, "--out", str(out), "--no-figures"]) == 1
    assert "exists" in one_line_error(capsys) and not out.exists()
    assert path.read_bytes() == b"an earlier recording"
    assert main([*argv, "--out", str(out), "--no-figures", "--overwrite", "--json"]) in (0, 3)
    capsys.readouterr()
    assert steps_of(read_recording(path), "wheels/v")  # a new recording replaced it
