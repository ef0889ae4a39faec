"""The step record and observers of a run: told what the run is, shown every step as one
frozen record, closed however it ends."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from hbvs.config import resolve_config
from hbvs.record.runlog import read_log
from hbvs.robot.diffdrive import DiffDrive
from hbvs.runtime.step import RunInfo, Step
from hbvs.sim.run import simulate


class Recorder:
    def __init__(self, fail_at=None):
        self.info, self.views, self.closed, self.fail_at = None, [], 0, fail_at

    def start(self, run):
        self.info = run

    def step(self, view):
        if self.fail_at is not None and view.k == self.fail_at:
            raise RuntimeError("recorder broke")
        self.views.append(view)

    def close(self):
        self.closed += 1


def test_a_simulation_shows_every_step_to_its_observers():
    rec = Recorder()
    cfg = resolve_config(overrides={"fidelity": "points", "loop": {"duration_s": 3.0}})
    s = simulate(cfg, None, figures=False, observers=[rec])
    assert isinstance(rec.info, RunInfo) and rec.info.simulated and rec.info.target_image is None
    assert rec.closed == 1 and len(rec.views) == s["iterations"]
    view = rec.views[-1]
    assert isinstance(view, Step) and view.truth is not None and view.estimate is not None
    assert view.measurement.valid and view.k == len(rec.views) - 1
    robot = DiffDrive()
    for v in rec.views:  # what was sent is within the wheels, and the controller's direction
        left, right = robot.wheel_speeds(*v.sent)
        assert max(abs(left), abs(right)) <= robot.max_wheel_speed * (1 + 1e-12)
    assert [v.k for v in rec.views] == list(range(len(rec.views)))


def test_image_fidelity_hands_over_the_image_and_the_target():
    rec = Recorder()
    cfg = resolve_config(overrides={"loop": {"duration_s": 0.25}})
    simulate(cfg, None, figures=False, observers=[rec])
    assert rec.info.target_image.shape == (480, 640)
    assert rec.views[0].image.shape == (480, 640) and rec.views[0].estimate.fit is not None


def test_observers_are_closed_when_one_fails_mid_run():
    a, b = Recorder(fail_at=3), Recorder()
    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 3.0}})
    with pytest.raises(RuntimeError, match="recorder broke"):
        simulate(cfg, None, figures=False, observers=[a, b])
    assert a.closed == b.closed == 1


def test_every_observer_is_closed_when_one_fails_to_close():
    class Bad(Recorder):
        def close(self):
            super().close()
            raise OSError("disk full")

    first, good = Bad(), Recorder()
    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 1.0}})
    with pytest.raises(OSError, match="disk full"):
        simulate(cfg, None, figures=False, observers=[first, good])
    assert first.closed == good.closed == 1


def test_an_observer_that_cannot_start_leaves_nothing_open(tmp_path):
    class Unstartable(Recorder):
        def start(self, run):
            raise OSError("no such device")

    before = Recorder()
    cfg = resolve_config(overrides={"fidelity": "model", "loop": {"duration_s": 1.0}})
    with pytest.raises(OSError, match="no such device"):
        simulate(cfg, tmp_path / "run", figures=False, observers=[before, Unstartable()])
    assert before.info is not None and before.closed == 1 and before.views == []
    assert read_log(tmp_path / "run" / "log.csv")["step"] == []  # the log was closed, empty


def test_the_record_is_what_the_log_holds_with_the_command_delay(tmp_path):
    """With the default one-sample delay, ``sent`` is the log's v_cmd, w_cmd and ``applied`` its
    v, w (the command of the step before): observers see what the loop did, not a recomputation.
    """
    rec = Recorder()
    cfg = resolve_config(overrides={"fidelity": "points", "loop": {"duration_s": 2.0}})
    assert cfg.loop.delay_samples == 1
    simulate(cfg, tmp_path / "run", figures=False, observers=[rec])
    log = read_log(tmp_path / "run" / "log.csv")
    steps = rec.views
    assert len(steps) == len(log["step"]) > 10
    moving = [s for s in steps if s.sent != (0.0, 0.0)]
    assert moving, "the robot should have been sent a command"
    rows = zip(log["v_cmd"], log["w_cmd"], log["v"], log["w"], strict=True)
    for s, row in zip(steps, rows, strict=True):
        assert (f"{s.sent[0]:.10g}", f"{s.sent[1]:.10g}") == row[:2]
        assert (f"{s.applied[0]:.10g}", f"{s.applied[1]:.10g}") == row[2:]
    assert steps[0].applied == (0.0, 0.0)  # nothing reaches the wheels before the first command
    for before, now in itertools.pairwise(steps):
        if now.command.status.value == "running" and before.command.status.value == "running":
            assert now.applied == before.sent
    with pytest.raises(dataclasses.FrozenInstanceError):
        steps[0].k = 5
