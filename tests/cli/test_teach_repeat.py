"""hbvs teach and hbvs repeat: a taught route repeated from the command line; every bad route
or output a one-line error, exit 1, and nothing in the route folder changed."""

from __future__ import annotations

import json
import math
import os
import re

import pytest

from hbvs.cli import main

from ..support import one_line_error


@pytest.fixture(scope="module")
def route(tmp_path_factory):
    folder = tmp_path_factory.mktemp("taught") / "route"
    assert main(["teach", "--fidelity", "points", "--no-figures", "--out", str(folder)]) == 0
    return folder


def _files(folder):
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*")}


def test_teach_then_repeat_prints_what_was_done(route, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "run"
    assert main(["repeat", str(route), "--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "repeated 10 keys" in text and "cross-track" in text and "last key reached" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reached_target"] and summary["route"] == str(route)
    assert (out / "log.csv").is_file() and (out / "config.toml").is_file()


def test_a_repeat_that_misses_its_last_key_does_not_say_it_repeated_the_route(
    route, tmp_path, capsys
):
    """The blind odometry replay on wheels that move 10% more than they say misses the last
    key: no "repeated 10 keys in ... x the teaching" (a time ratio of a route not repeated),
    but what it did, and exit status 3."""
    capsys.readouterr()
    args = ["repeat", str(route), "--no-figures", "--method", "odometry", "--fault", "odometry"]
    assert main([*args, "--out", str(tmp_path / "r")]) == 3
    text = capsys.readouterr().out
    assert "repeated" not in text and "x the teaching" not in text
    assert "followed a route of 10 keys for " in text and "without reaching its last" in text
    assert "last key NOT reached" in text


def test_teach_json_names_the_keys(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["teach", "--shape", "straight", "--fidelity", "points", "--json", "--no-figures"]
    assert main([*args, "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["shape"] == "straight" and s["keys"] == len(s["key_reasons"]) >= 5
    assert s["key_reasons"][0] == "start" and s["key_reasons"][-1] == "end"


def _broken(tmp_path, route, change):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(route, copy)
    change(copy)
    return copy


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda r: (r / "route.json").unlink(), r"no route\.json in it"),
        (lambda r: (r / "route.json").write_text("{"), "damaged"),
        (
            lambda r: (r / "route.json").write_text(
                json.dumps({**json.loads((r / "route.json").read_text()), "keys": []})
            ),
            "no keys: teach a route that moves",
        ),
        (lambda r: (r / "camera.yaml").write_text("nonsense: 1\n"), "camera"),
    ],
    ids=["no route file", "damaged", "empty", "bad calibration"],
)
def test_a_bad_route_is_one_line_and_exit_1_and_it_is_left_as_it_was(
    route, tmp_path, capsys, change, match
):
    bad = _broken(tmp_path, route, change)
    before = _files(bad)
    capsys.readouterr()
    assert main(["repeat", str(bad), "--out", str(tmp_path / "run")]) == 1
    assert re.search(match, one_line_error(capsys))
    assert _files(bad) == before and not (tmp_path / "run").exists()


def test_missing_route_another_camera_and_outputs_inside_the_route_are_refused(
    route, tmp_path, capsys
):
    before = _files(route)
    assert main(["repeat", str(tmp_path / "nowhere")]) == 1
    assert "does not exist: teach one first" in one_line_error(capsys)
    other = tmp_path / "other.toml"
    other.write_text("[camera]\nwidth = 320\n")
    assert main(["repeat", str(route), "--config", str(other), "--out", str(tmp_path / "a")]) == 1
    assert "taught with another camera" in one_line_error(capsys)
    assert main(["repeat", str(route), "--out", str(route / "run")]) == 1
    assert "inside the folder" in one_line_error(capsys)
    assert main(["teach", "--fidelity", "points", "--out", str(route)]) == 1
    assert "not empty" in one_line_error(capsys)
    assert _files(route) == before


@pytest.mark.slow
def test_teach_over_a_route_with_overwrite_replaces_its_own_files(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["teach", "--shape", "straight", "--fidelity", "image", "--no-figures", "--rate", "5"]
    assert main([*args, "--out", str(out)]) == 0
    keys = sorted((out / "keys").glob("key_*.png"))
    (out / "notes.txt").write_text("mine")
    assert main([*args, "--shape", "straight", "--fidelity", "points", "--out", str(out)]) == 1
    assert (
        main(
            [
                "teach",
                "--shape",
                "straight",
                "--fidelity",
                "points",
                "--no-figures",
                "--out",
                str(out),
                "--overwrite",
            ]
        )
        == 0
    )
    assert (out / "notes.txt").read_text() == "mine"
    assert not any(k.exists() for k in keys)  # a points route has no key images: none stale
    assert os.path.getsize(out / "route.json") > 0


def _pose_xz(message):
    return message.pose.position.x, message.pose.position.z


@pytest.mark.slow
def test_a_repeat_records_its_bag_and_rerun_file_in_the_route_frame(route, tmp_path, capsys):
    """The follower's pose and the true pose, both in the taught start's frame: they agree to
    centimetres, end at the last key's pose, and the map draws the taught path."""
    from hbvs.route.folder import read_route

    from ..bags import bag_types, read_bag
    from ..record.test_rerun_log import read_recording, steps_of

    bag, rrd = tmp_path / "bag", tmp_path / "run.rrd"
    argv = ["repeat", str(route), "--no-figures", "--json", "--out", str(tmp_path / "run")]
    assert main([*argv, "--bag", str(bag), "--rerun", str(rrd)]) == 0
    steps = json.loads(capsys.readouterr().out)["iterations"]
    types = bag_types(bag)
    assert "/camera/image_raw" not in types  # points fidelity: no images
    assert types["/cmd_vel"][1] == types["/hbvs/true_pose"][1] == steps
    assert types["/hbvs/estimated_pose"][1] >= steps - 5  # localised within a few steps
    messages = read_bag(bag)
    truth = dict(messages["/hbvs/true_pose"])
    estimated = dict(messages["/hbvs/estimated_pose"])
    frames = {m.header.frame_id for m in [*truth.values(), *estimated.values()]}
    assert frames == {"route_optical_frame"}
    gaps = [math.dist(_pose_xz(estimated[t]), _pose_xz(truth[t])) for t in estimated]
    assert sorted(gaps)[len(gaps) // 2] < 0.01 and max(gaps) < 0.05
    last = read_route(route).keys[-1].pose
    assert math.dist(_pose_xz(truth[max(truth)]), (last.x, last.z)) < 0.005
    rec = read_recording(rrd)
    strips = rec["map/route"]["static"]["LineStrips2D:strips"]
    assert len(strips) == 1 and len(strips[0]) == len(read_route(route).path)
    assert "map/wall" not in rec  # no wall at the target: a route has no one target
    assert len(steps_of(rec, "map/true/path")) == steps
    assert len(steps_of(rec, "map/estimated/pose")) == types["/hbvs/estimated_pose"][1]


@pytest.mark.slow
def test_an_image_teaching_records_every_frame_in_its_bag(tmp_path, capsys):
    bag = tmp_path / "bag"
    argv = ["teach", "--shape", "straight", "--no-figures", "--json", "--bag", str(bag)]
    assert main([*argv, "--out", str(tmp_path / "route")]) == 0
    steps = json.loads(capsys.readouterr().out)["iterations"]
    from ..bags import bag_types, read_bag

    types = bag_types(bag)
    assert types["/camera/image_raw"] == ("sensor_msgs/msg/Image", steps)
    messages = read_bag(bag)
    truth, odometry = messages["/hbvs/true_pose"], messages["/hbvs/estimated_pose"]
    assert len(truth) == len(odometry) == steps
    # teaching in simulation: odometry and truth agree (no fault), step by step
    pairs = zip(truth, odometry, strict=True)
    assert max(math.dist(_pose_xz(a), _pose_xz(b)) for (_, a), (_, b) in pairs) < 1e-3


def test_a_fault_deletes_keys_from_a_copy_and_moves_the_start(route, tmp_path, capsys):
    before = _files(route)
    out = tmp_path / "run"
    argv = ["repeat", str(route), "--fault", "missing3", "--no-figures", "--json"]
    assert main([*argv, "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["keys"] == 7 and s["route"] == str(out / "route-missing3")
    assert json.loads((out / "route-missing3" / "route.json").read_text())["deleted_keys"]
    assert _files(route) == before  # the taught route as it was
    out = tmp_path / "off"
    argv = ["repeat", str(route), "--fault", "start_off", "--no-figures", "--json"]
    assert main([*argv, "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    taught = json.loads((route / "route.json").read_text())["path_truth"]
    assert s["start"]["x_m"] == pytest.approx(taught["x_m"][0] + 0.2) and s["reached_target"]
    with pytest.raises(SystemExit) as exited:
        main(["repeat", str(route), "--fault", "kidnap", "--robot", "dry-run", "--camera", "0"])
    assert exited.value.code == 2 and "--fault is for simulation" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--duration", "5"], "--duration is for repeating on a robot"),
        (["--calibration", "camera.yaml"], "--calibration is for repeating on a robot"),
        (["--fault", "start_off", "--start-offset", "0.1,0,0"], "moves the start itself"),
    ],
)
def test_options_that_do_nothing_in_simulation_are_refused(route, tmp_path, capsys, extra, match):
    with pytest.raises(SystemExit) as exited:
        main(["repeat", str(route), "--out", str(tmp_path / "r"), *extra])
    assert exited.value.code == 2 and match in capsys.readouterr().err


def test_a_repeat_never_writes_over_a_route(route, tmp_path, capsys):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(route, copy)
    before = _files(copy)
    assert main(["repeat", str(route), "--out", str(copy), "--overwrite"]) == 1
    assert "holds a route (route.json)" in one_line_error(capsys)
    assert _files(copy) == before
