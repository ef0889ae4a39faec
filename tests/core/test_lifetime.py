"""Lifetimes: leaving a ``with`` block closes a source and stops a drive, however it is left."""

from __future__ import annotations

import pytest

from hbvs.core.geometry import Pose
from hbvs.core.lifetime import Closing, Stopping
from hbvs.record.frames import FrameRecorder
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.dryrun import DryRunDrive
from hbvs.sim.world import SimDrive, Wall, World
from hbvs.sources.frames import FolderSource


def test_a_drive_is_stopped_on_leaving_its_block_even_by_an_exception():
    from hbvs.core.camera import Camera

    world = World(Camera.from_fov(64, 48, 60.0), Wall(), Pose(0.0, -0.5, 0.0))
    with pytest.raises(RuntimeError), SimDrive(world, DiffDrive()) as drive:
        drive.apply(0.05, 0.0, 0.1)
        assert not drive.stopped
        raise RuntimeError("camera unplugged")
    assert drive.stopped
    with DryRunDrive(DiffDrive()) as dry:
        dry.apply(0.05, 0.1, 0.1)
    assert dry.stops == 1


def test_a_source_and_a_recorder_are_closed_on_leaving(tmp_path):
    import numpy as np

    with FrameRecorder(tmp_path / "rec") as rec:
        rec.write(0.0, np.zeros((4, 4), np.uint8))
    assert rec._f.closed
    closed = []

    class Counted(FolderSource):
        def close(self):
            closed.append(1)

    with pytest.raises(KeyError), Counted(tmp_path / "rec"):
        raise KeyError("x")
    assert closed == [1]


def test_the_bases_name_what_a_subclass_must_define():
    with pytest.raises(NotImplementedError), Closing():
        pass
    with pytest.raises(NotImplementedError), Stopping():
        pass
