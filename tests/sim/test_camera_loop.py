"""Camera in the loop: the default image-mode run, points against image, reproducibility,
losing the target, the rig source, the video."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.record.runlog import read_log
from hbvs.sim.run import simulate

from ..support import log_without_timings


def _run(out=None, **overrides):
    return simulate(resolve_config(overrides=overrides), out, figures=False)


def _path(folder):
    log = read_log(folder / "log.csv")
    return np.array(
        [
            [float(log[k][i]) for k in ("t_s", "x_m", "z_m", "phi_deg")]
            for i in range(len(log["step"]))
        ]
    )


@pytest.fixture(scope="module")
def image_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("image")
    return _run(out), out


@pytest.mark.slow
def test_image_mode_default_start_converges(image_run):
    s, _ = image_run
    assert s["fidelity"] == "image" and s["controller"] == "fov_homing"
    assert s["stop_reason"] == "converged" and s["target_in_view"]
    assert s["final_error"]["position_m"] <= 0.01
    assert s["final_error"]["heading_deg"] <= 0.5


@pytest.mark.slow
def test_image_mode_seed_law_with_homography_epipoles_converges():
    """The report's law, fed by the real vision on rendered images at 10 Hz (issue 4)."""
    s = _run(controller={"name": "seed"})
    assert s["case"] == 1 and s["stop_reason"] == "converged"
    assert s["final_error"]["position_m"] <= 0.01
    assert s["final_error"]["heading_deg"] <= 0.5


@pytest.mark.slow
def test_points_mode_agrees_with_image_mode(image_run, tmp_path):
    """Same start and seed: the paths stay within 1.5 cm and 5 deg of each other, both home.

    Points mode (0.5 px noise on fewer, sparser points, 10% outliers) is the noisier of the
    two; the seed's psi-based reference turns psi noise into heading wobble of a few degrees.
    """
    s_img, out_img = image_run
    assert s_img["reached_target"]
    s_pts = _run(tmp_path, fidelity="points")
    assert s_pts["reached_target"]
    a, b = _path(out_img), _path(tmp_path)
    # the approaches take the same time; the endgame then lasts as long as each fidelity's noise
    # asks (more settles where an estimate is noisier): step by step only up to the first
    # arrival, and then the arrival times and the places the paths pass through
    arrive_a, arrive_b = _arrival(out_img), _arrival(tmp_path)
    assert abs(arrive_a - arrive_b) < 2.0
    n = int(np.searchsorted(a[:, 0], min(arrive_a, arrive_b)))
    assert n > 30  # the approach: 3 s and more of steps side by side
    assert np.hypot(a[:n, 1] - b[:n, 1], a[:n, 2] - b[:n, 2]).max() < 0.015
    assert np.abs(a[:n, 3] - b[:n, 3]).max() < 5.0
    apart = np.linalg.norm(a[:, None, 1:3] - b[None, :, 1:3], axis=2)
    assert max(apart.min(axis=0).max(), apart.min(axis=1).max()) < 0.005


def _arrival(folder):
    """When the approach ended: the first step standing still to settle (phase 2)."""
    log = read_log(folder / "log.csv")
    return next(float(t) for t, ph in zip(log["t_s"], log["phase"], strict=True) if ph == "2")


@pytest.mark.slow
def test_same_seed_same_run_bit_for_bit(tmp_path):
    short = {"loop": {"duration_s": 1.5}, "random_seed": 4}
    _run(tmp_path / "a", **short)
    _run(tmp_path / "b", **short)
    _run(tmp_path / "c", **{**short, "random_seed": 5})
    # bit for bit, but for the stage timings (wall-clock durations)
    a = log_without_timings(tmp_path / "a" / "log.csv")
    assert a == log_without_timings(tmp_path / "b" / "log.csv")
    assert a != log_without_timings(tmp_path / "c" / "log.csv")


def test_losing_the_target_ends_safely_with_the_robot_still(tmp_path):
    # turned 60 deg to the left, the camera sees only the wall's edge: too few matches
    s = _run(
        tmp_path,
        fidelity="points",
        start={"x_m": 0.0, "z_m": -0.4, "phi_deg": 60.0},
        loop={"lost_timeout_s": 1.0},
        controller={"search": {"enabled": False}},  # searching is tests/sim/test_room.py's
    )
    assert s["stop_reason"] == "target lost"
    assert "too few" in s["message"]
    log = read_log(tmp_path / "log.csv")
    assert all(float(v) == 0.0 for v in log["v"]) and all(float(w) == 0.0 for w in log["w"])
    assert s["final_pose"] == {"x_m": 0.0, "z_m": -0.4, "phi_deg": pytest.approx(60.0)}


@pytest.mark.slow
def test_rig_source_in_image_mode(tmp_path):
    s = _run(
        tmp_path,
        scene={"rig": True},
        vision={"epipoles": "rig"},
        controller={"name": "seed"},
        loop={"duration_s": 1.0},
    )
    log = read_log(tmp_path / "log.csv")
    psi = [float(v) for v in log["psi_deg"] if v]
    assert len(psi) == len(log["step"]) >= 10  # computed every 4th frame, held in between
    x, z = float(log["x_m"][0]), float(log["z_m"][0])
    assert psi[0] == pytest.approx(-math.degrees(math.atan(x / z)), abs=1.0)
    assert len(set(psi[:4])) == 1 and psi[4] != psi[0]
    assert s["case"] == 1


@pytest.mark.slow
def test_video_of_a_run(tmp_path):
    import imageio_ffmpeg

    video = tmp_path / "run.mp4"
    simulate(
        resolve_config(overrides={"fidelity": "points", "loop": {"duration_s": 2.0}}),
        tmp_path,
        figures=False,
        video=video,
    )
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames == 21


@pytest.mark.slow
def test_tracking_at_30_hz_homes_as_sift_at_10_hz(image_run, tmp_path):
    s10, _ = image_run
    s30 = _run(tmp_path, vision={"frontend": "tracking"}, loop={"rate_hz": 30})
    assert s30["stop_reason"] == "converged" and s30["target_in_view"]
    assert s30["final_error"]["position_m"] <= 0.01 and s30["final_error"]["heading_deg"] <= 0.5
    assert s30["final_error"]["position_m"] <= s10["final_error"]["position_m"] + 0.002
    assert s30["sim_time_s"] <= s10["sim_time_s"] + 3.0
    log = read_log(tmp_path / "log.csv")
    assert any(v for v in log["ms_tracking"])  # the log holds the stage timings
