"""Rerun recordings: what a run writes to its .rrd file, read back with Rerun's own reader."""

from __future__ import annotations

import importlib.metadata
import math
from dataclasses import replace

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.control.base import Command, Status
from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError
from hbvs.core.measurement import Measurement
from hbvs.record import rerun_log
from hbvs.record.rerun_log import RerunRecorder, check_rerun_output, require_rerun
from hbvs.record.rerun_shapes import (
    Trail,
    border,
    heading_vector,
    status_text,
    target_outline,
    wall_ends,
)
from hbvs.runtime.step import RunInfo, Step
from hbvs.sim.run import simulate

#: Entities logged at every step of a simulation (points and image fidelity alike).
EVERY_STEP = (
    "camera/inliers",
    "camera/outline",
    "target/inliers",
    "map/true/path",
    "map/true/pose",
    "map/estimated/path",
    "map/estimated/pose",
    "h13/measured",
    "h33/measured",
    "wheels/v",
    "wheels/w",
)
#: Entities logged once, before the first step.
ONCE = ("camera/frame", "map/wall", "map/target", "run/config")


def read_recording(path) -> dict[str, dict]:
    """Every entity of a .rrd file, as Rerun's chunk reader gives it back.

    Returns ``{entity: {"static": {component: value}, "rows": [(step, time_s, {component:
    value})]}}`` with entity paths without the leading ``/`` and rows in step order.
    """
    from rerun.chunk import RrdReader

    out: dict[str, dict] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        entry = out.setdefault(chunk.entity_path.lstrip("/"), {"static": {}, "rows": []})
        batch = chunk.to_record_batch()
        data = [n for n in batch.schema.names if ":" in n]
        if chunk.is_static:
            entry["static"].update({n: batch.column(n).to_pylist()[-1] for n in data})
            continue
        steps = batch.column("step").to_pylist()
        times = batch.column("time").cast("int64").to_pylist()
        values = {n: batch.column(n).to_pylist() for n in data}
        for i, (k, t) in enumerate(zip(steps, times, strict=True)):
            entry["rows"].append((k, t / 1e9, {n: values[n][i] for n in data}))
    for entry in out.values():
        entry["rows"].sort(key=lambda row: row[0])
    return out


def steps_of(rec: dict, entity: str) -> list[int]:
    """The steps at which ``entity`` was logged."""
    return [k for k, _, _ in rec[entity]["rows"]]


class Keep:
    """An observer that keeps what it saw (to compare the recording with)."""

    def __init__(self):
        self.views = []

    def start(self, run):
        self.info = run

    def step(self, view):
        self.views.append(view)

    def close(self):
        pass


def test_a_points_run_logs_every_step_on_the_step_and_time_timelines(tmp_path):
    path = tmp_path / "run.rrd"
    cfg = resolve_config(overrides={"fidelity": "points", "loop": {"duration_s": 2.0}})
    keep = Keep()
    s = simulate(cfg, None, figures=False, observers=[RerunRecorder(path), keep])
    n = s["iterations"]
    rec = read_recording(path)
    assert n == 21
    for entity in EVERY_STEP:
        assert steps_of(rec, entity) == list(range(n)), entity
        assert [t for _, t, _ in rec[entity]["rows"]] == pytest.approx([k / 10 for k in range(n)])
    for entity in ONCE:
        assert rec[entity]["static"] and not rec[entity]["rows"], entity
    assert "camera/image" not in rec and "target/image" not in rec  # points: no images
    from rerun.chunk import RrdReader

    assert len(RrdReader(path).blueprints()) == 1  # the file opens with its layout
    # the numbers are the run's: h13 measured, v the wheels carry out, the true pose, the inliers
    for (_, _, row), view in zip(rec["h13/measured"]["rows"], keep.views, strict=True):
        assert row["Scalars:scalars"] == [pytest.approx(view.measurement.h13)]
    assert [r[2]["Scalars:scalars"][0] for r in rec["wheels/v"]["rows"]] == pytest.approx(
        [v.applied[0] for v in keep.views]
    )
    assert any(v.applied != v.sent for v in keep.views)  # the delay: not the command just sent
    last = keep.views[-1]
    x, y = rec["map/true/pose"]["rows"][-1][2]["Arrows2D:origins"][0]
    assert (x, y) == pytest.approx((last.truth.x, -last.truth.z), abs=1e-6)
    path_now = rec["map/true/path"]["rows"][-1][2]["LineStrips2D:strips"][0]
    assert len(path_now) == n and path_now[0] == pytest.approx([0.12, 0.40], abs=1e-6)
    dots = rec["camera/inliers"]["rows"][-1][2]["Points2D:positions"]
    assert len(dots) == last.estimate.fit.n_inliers > 20


def test_the_seed_law_logs_the_references_and_status_changes_only(tmp_path):
    path = tmp_path / "seed.rrd"
    cfg = resolve_config(
        overrides={
            "fidelity": "points",
            "controller": {"name": "seed"},
            "loop": {"duration_s": 1.0},
        }
    )
    keep = Keep()
    simulate(cfg, None, figures=False, observers=[RerunRecorder(path), keep])
    rec = read_recording(path)
    refs = [v.command.telemetry.get("h13_ref", math.nan) for v in keep.views]
    logged = [k for k, ref in enumerate(refs) if math.isfinite(ref)]
    assert len(logged) >= len(keep.views) - 1 > 5
    assert steps_of(rec, "h13/reference") == steps_of(rec, "h33/reference") == logged
    got = [row["Scalars:scalars"][0] for _, _, row in rec["h13/reference"]["rows"]]
    assert got == pytest.approx([refs[k] for k in logged])
    texts = [status_text(v.command) for v in keep.views]
    changes = [k for k, text in enumerate(texts) if k == 0 or text != texts[k - 1]]
    assert steps_of(rec, "status") == changes and len(changes) < len(texts)


def test_image_fidelity_logs_each_image_and_the_target_once(tmp_path):
    path = tmp_path / "img.rrd"
    cfg = resolve_config(
        overrides={"loop": {"duration_s": 0.3}, "camera": {"width": 320, "height": 240}}
    )
    keep = Keep()
    s = simulate(cfg, None, figures=False, observers=[RerunRecorder(path), keep])
    rec = read_recording(path)
    n = s["iterations"]
    assert n == 4
    assert steps_of(rec, "camera/image") == list(range(n))
    for entity in EVERY_STEP:
        assert steps_of(rec, entity) == list(range(n)), entity
    fmt = rec["target/image"]["static"]["Image:format"][0]
    assert (fmt["width"], fmt["height"]) == (320, 240) and not rec["target/image"]["rows"]
    row = rec["camera/image"]["rows"][2][2]
    pixels = np.array(row["Image:buffer"], np.uint8).reshape(240, 320)
    assert np.array_equal(pixels, keep.views[2].image)  # as it came, grey, not re-encoded


def _info(camera, target=None, simulated=False):
    return RunInfo(resolve_config(), camera, target, simulated)


def _view(k, image=None, estimate=None, command=None):
    m = Measurement.invalid(0.1 * k, "none")
    command = command or Command(0.0, 0.0)
    return Step(k, 0.1 * k, m, command, (0.0, 0.0), (0.0, 0.0), image, estimate)


def _estimate(t=0.0):
    from hbvs.vision.interpret import Estimate

    return Estimate(Measurement.invalid(t, "none"))


def test_each_image_is_recorded_as_it_was_at_its_step_even_in_a_reused_buffer(tmp_path):
    cam = Camera.from_fov(8, 6, 60.0)
    recorder = RerunRecorder(tmp_path / "buf.rrd")
    recorder.start(_info(cam))
    buffer = np.zeros((6, 8), np.uint8)
    for k in range(3):
        buffer[:] = 10 * (k + 1)
        recorder.step(_view(k, image=buffer, estimate=_estimate()))  # a new frame each step
        buffer = buffer.copy() if k == 0 else buffer  # step 2 reuses step 1's array
    buffer[:] = 255
    recorder.close()
    rows = read_recording(tmp_path / "buf.rrd")["camera/image"]["rows"]
    assert [row[0] for row in rows] == [0, 1, 2]
    assert [set(np.ravel(row[2]["Image:buffer"])) for row in rows] == [{10}, {20}, {30}]


def test_each_step_records_its_own_frame_and_a_dropped_one_none(tmp_path):
    """A step's image is the frame of that step: every one is recorded, and a step without one
    (a dropped frame) records none.
    """
    cam = Camera.from_fov(8, 6, 60.0)
    recorder = RerunRecorder(tmp_path / "frames.rrd")
    recorder.start(_info(cam))
    a, b = np.zeros((6, 8), np.uint8), np.ones((6, 8), np.uint8)
    for k, image in enumerate([a, a, None, b, a]):
        recorder.step(_view(k, image=image))
    e = _estimate()
    for k, (image, est) in enumerate([(a, e), (None, None), (b, e)], start=5):
        recorder.step(_view(k, image=image, estimate=est))
    recorder.close()
    rec = read_recording(tmp_path / "frames.rrd")
    assert steps_of(rec, "camera/image") == [0, 1, 3, 4, 5, 7]


def test_bgr_frames_keep_their_colours(tmp_path):
    cam = Camera.from_fov(8, 6, 60.0)
    recorder = RerunRecorder(tmp_path / "bgr.rrd")
    recorder.start(_info(cam))
    frame = np.zeros((6, 8, 3), np.uint8)
    frame[..., 0] = 200  # blue in OpenCV's order
    recorder.step(_view(0, image=frame))
    recorder.close()
    row = read_recording(tmp_path / "bgr.rrd")["camera/image"]["rows"][0][2]
    assert row["Image:format"][0]["color_model"] == 4  # ColorModel.BGR (L is 1)
    assert np.array(row["Image:buffer"]).reshape(6, 8, 3)[0, 0].tolist() == [200, 0, 0]


def test_the_file_is_finished_however_the_run_ends(tmp_path):
    class Broken(Keep):
        def step(self, view):
            if view.k == 3:
                raise RuntimeError("recorder broke")

    path = tmp_path / "cut.rrd"
    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 3.0}})
    recorder = RerunRecorder(path)  # still held: the file is finished by close, not by exit
    with pytest.raises(RuntimeError, match="recorder broke"):
        simulate(cfg, None, figures=False, observers=[recorder, Broken()])
    from rerun.chunk import RrdReader

    assert len(RrdReader(path).store()) > 0  # the index at the end is there (a whole file)
    assert steps_of(read_recording(path), "wheels/v") == [0, 1, 2, 3]


def test_the_trail_stays_short_and_keeps_the_start_and_the_newest_point():
    trail = Trail(most=64)
    for i in range(10_000):
        line = trail.add(float(i), 0.0)
        assert len(line) <= 65
        assert line[-1].tolist() == [i, 0.0] and line[0].tolist() == [0.0, 0.0]
    xs = line[:, 0]
    assert np.all(np.diff(xs) > 0) and len(line) > 32  # in order, thinned, not emptied


def test_the_outline_is_the_target_border_through_the_homography():
    cam = Camera.from_fov(640, 480, 60.0)
    H = np.array([[0.5, 0.0, 100.0], [0.0, 0.5, 50.0], [0.0, 0.0, 1.0]])
    out = target_outline((640, 480), cam, H)
    corners = [[100, 50], [419.5, 50], [419.5, 289.5], [100, 289.5], [100, 50]]
    assert np.allclose(out, corners)
    behind = H.copy()
    behind[2] = [-0.01, 0.0, 1.0]  # the right part of the target maps behind the camera
    assert target_outline((640, 480), cam, behind) is None


def test_with_a_distorting_lens_the_outline_is_drawn_where_the_lens_puts_it():
    ideal = Camera.from_fov(640, 480, 60.0)
    cam = Camera(640, 480, ideal.K, np.array([-0.3, 0.1, 0.0, 0.0, 0.0]))
    out = target_outline((640, 480), cam, np.eye(3))
    assert len(out) == 4 * 16 + 1
    assert np.allclose(out, border(640, 480, 16), atol=1e-6)  # identity: the border itself
    shift = np.array([[1.0, 0.0, 30.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    moved = target_outline((640, 480), cam, shift)
    shifted = cam.undistort_points(border(640, 480, 16)) + np.array([30.0, 0.0])
    expected = cam.distort_points(shifted)
    assert np.allclose(moved, expected, atol=1e-6)
    assert not np.allclose(moved, border(640, 480, 16) + np.array([30.0, 0.0]), atol=0.5)


def test_the_map_is_seen_from_above_with_forward_up():
    assert heading_vector(0.0, 1.0) == pytest.approx((0.0, -1.0))  # +z is up the screen
    assert heading_vector(math.pi / 2, 1.0) == pytest.approx((-1.0, 0.0))  # a left turn: left
    assert np.allclose(wall_ends(0.5, 0.0, 1.2), [[-0.6, 0.5], [0.6, 0.5]])
    ends = wall_ends(0.5, 30.0, 1.0)
    n = np.array([math.sin(math.radians(30)), math.cos(math.radians(30))])
    assert ends @ n == pytest.approx([0.5, 0.5]) and np.linalg.norm(ends[1] - ends[0]) == 1.0


def test_the_status_line_names_the_phase_and_the_search_mode():
    running = Command(0.1, 0.0, Status.RUNNING, "", {"phase": 3.0, "search": 0.0})
    assert status_text(running) == "running, phase turn, search homing"
    held = Command.stop(Status.HOLD, "frame dropped")
    assert status_text(held) == "hold: frame dropped"


def test_the_real_run_map_draws_the_wall_at_the_controllers_estimate(tmp_path):
    cfg = resolve_config(
        overrides={"controller": {"fov_homing": {"wall_distance_estimate_m": 0.8}}}
    )
    cam = Camera.from_fov(8, 6, 60.0)
    for simulated, d in ((False, 0.8), (True, cfg.scene.wall_distance_m)):
        path = tmp_path / f"wall-{simulated}.rrd"
        recorder = RerunRecorder(path)
        recorder.start(RunInfo(cfg, cam, None, simulated))
        recorder.step(_view(0))
        recorder.close()
        strip = read_recording(path)["map/wall"]["static"]["LineStrips2D:strips"][0]
        assert [y for _, y in strip] == pytest.approx([-d, -d])


def test_a_run_without_a_step_leaves_no_file_and_an_existing_one_as_it_was(tmp_path):
    cam = Camera.from_fov(8, 6, 60.0)
    fresh, old = tmp_path / "fresh.rrd", tmp_path / "old.rrd"
    old.write_bytes(b"an earlier recording")
    for path in (fresh, old):
        recorder = RerunRecorder(path)
        recorder.start(_info(cam))
        recorder.close()
        recorder.step(_view(0))  # closed: nothing more is written
    assert not fresh.exists() and old.read_bytes() == b"an earlier recording"


def test_rerun_is_required_in_the_pinned_range(monkeypatch, tmp_path):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(rerun_log.importlib.metadata, "version", missing)
    with pytest.raises(ConfigError, match=r"pip install 'hbvs\[rerun\]'"):
        require_rerun()
    with pytest.raises(ConfigError, match=r"needs rerun-sdk"):  # the output check asks first
        check_rerun_output(tmp_path / "run.rrd")
    monkeypatch.setattr(rerun_log.importlib.metadata, "version", lambda name: "0.40.1")
    with pytest.raises(ConfigError, match=r"found 0.40.1.*hbvs\[rerun\]"):
        require_rerun()
    monkeypatch.setattr(rerun_log.importlib.metadata, "version", lambda name: "0.42.0")
    with pytest.raises(ConfigError, match=r"found 0\.42\.0"):
        require_rerun()
    monkeypatch.setattr(rerun_log.importlib.metadata, "version", lambda name: "0.41.3")
    require_rerun()
    monkeypatch.setenv("RERUN", "off")
    with pytest.raises(ConfigError, match="RERUN=off"):
        require_rerun()


def test_the_output_is_checked_before_any_work(tmp_path):
    target = tmp_path / "target.rrd"
    target.write_bytes(b"x")
    with pytest.raises(ConfigError, match=r"exists.*--overwrite"):
        check_rerun_output(target)
    assert check_rerun_output(target, overwrite=True) == target
    with pytest.raises(ConfigError, match="is an input"):
        check_rerun_output(target, overwrite=True, inputs=[target])
    with pytest.raises(ConfigError, match=r"\.mp4 is not supported; use \.rrd"):
        check_rerun_output(tmp_path / "run.mp4")
    with pytest.raises(ConfigError, match="does not exist"):
        check_rerun_output(tmp_path / "nowhere" / "run.rrd")
    out = tmp_path / "out"
    assert check_rerun_output(out / "run.rrd", created=[out]) == out / "run.rrd"
    assert not out.exists()  # nothing is created by the check


def test_an_estimate_whose_fit_does_not_match_its_matches_draws_no_inliers(tmp_path):
    """Only a fit over the estimate's own matches says which of them are inliers."""
    from hbvs.vision.features import Matches
    from hbvs.vision.homography import HomographyFit
    from hbvs.vision.interpret import Estimate

    cam = Camera.from_fov(8, 6, 60.0)
    pts = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 1.0]])
    matches = Matches(pts, pts + 1.0, np.zeros(3))
    good = Estimate(
        Measurement.invalid(0.0, "x"),
        np.eye(3),
        HomographyFit(np.eye(3), np.array([True, False, True]), 3, 0.1),
        matches,
    )
    bad = replace(good, fit=replace(good.fit, inliers=np.array([True, True])))
    recorder = RerunRecorder(tmp_path / "fit.rrd")
    recorder.start(_info(cam))
    recorder.step(_view(0, estimate=good))
    recorder.step(_view(1, estimate=bad))
    recorder.close()
    rows = read_recording(tmp_path / "fit.rrd")["camera/inliers"]["rows"]
    assert [k for k, _, _ in rows] == [0]
    assert rows[0][2]["Points2D:positions"] == [[2.0, 2.0], [4.0, 2.0]]
