"""Observers of a run: told what the run is, shown every step, closed however it ends."""

from __future__ import annotations

import pytest

from hbvs.config import resolve_config
from hbvs.robot.diffdrive import DiffDrive
from hbvs.runtime.observe import RunInfo, StepView, close_all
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
    assert isinstance(view, StepView) and view.truth is not None and view.estimate is not None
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


def test_close_all_closes_every_observer_and_raises_the_first_failure():
    class Bad(Recorder):
        def close(self):
            super().close()
            raise OSError("disk full")

    first, good = Bad(), Recorder()
    with pytest.raises(OSError, match="disk full"):
        close_all([first, good])
    assert first.closed == good.closed == 1
