"""The run's MP4: written whole, or one error that says it will not play (the run kept)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.errors import OutputError
from hbvs.sim.video import VideoWriter, mp4_complete

pytest.importorskip("imageio_ffmpeg")


def _frames(n):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (48, 64, 3), np.uint8) for _ in range(n)]


def test_a_whole_mp4_is_complete_and_a_cut_one_is_not(tmp_path):
    path = tmp_path / "v.mp4"
    with VideoWriter(path, 10.0, (64, 48)) as writer:
        for frame in _frames(5):
            writer.write(frame)
    assert writer.frames == 5 and mp4_complete(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: data.find(b"moov") - 4])  # the encoder stopped before its trailer
    assert not mp4_complete(cut)
    zeros = tmp_path / "zeros.mp4"
    zeros.write_bytes(bytes(1000))
    assert not mp4_complete(zeros) and not mp4_complete(tmp_path / "none.mp4")


@pytest.mark.slow
def test_a_video_that_cannot_be_written_is_one_error_and_the_summary_is_kept(tmp_path):
    """/dev/full takes nothing: the run goes on, its summary is written, then one error."""
    from pathlib import Path

    from hbvs.sim.run import simulate

    config = resolve_config(overrides={"fidelity": "points", "loop": {"duration_s": 1.0}})
    with pytest.raises(OutputError, match=r"is not complete .* it will not play"):
        simulate(config, tmp_path, figures=False, video=Path("/dev/full"))
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["iterations"] == 11
    assert (tmp_path / "log.csv").is_file()
