"""Stop signals: SIGTERM, SIGHUP and SIGINT sent to real ``hbvs`` processes.

``hbvs run`` and ``hbvs drive`` drive the simulated e-puck (on a pty served from this process,
both protocols); the stop must reach it within 0.5 s of the signal, measured with the times the
simulated robot records as requests arrive (one clock: this process's ``time.monotonic``), and
nothing may move it after that. The exit status is 128 + N, the last line on stderr says which
signal, the run folder is finished (``summary.json`` says how the run ended). ``simulate`` and
``sweep`` keep and summarise what they did; a sweep's workers are gone.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from hbvs.core.geometry import Pose
from hbvs.record.runlog import read_log
from hbvs.robot.epuck_sim import SimulatedEpuck
from hbvs.sim.stream import MjpegServer

pytestmark = pytest.mark.slow

SIGNALS = (signal.SIGTERM, signal.SIGHUP, signal.SIGINT)
#: How long a stop may take to reach the robot after the signal, seconds.
STOP_WITHIN_S = 0.5
#: Generous bounds for a loaded machine: start-up, a run to its first command, an exit.
START_S, EXIT_S = 120.0, 120.0


def _keep_default_signals() -> None:  # pragma: no cover - runs in the child
    for s in SIGNALS:
        signal.signal(s, signal.SIG_DFL)


def _hbvs(args: list[str], cwd: Path) -> subprocess.Popen:
    """``python -m hbvs ARGS`` in its own process, with the stop signals at their defaults
    (a test runner started in the background may ignore SIGINT; its children would too)."""
    ignored = any(signal.getsignal(s) is signal.SIG_IGN for s in SIGNALS)
    return subprocess.Popen(
        [sys.executable, "-m", "hbvs", *args],
        cwd=cwd,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=_keep_default_signals if ignored else None,
    )


def _wait_for(proc: subprocess.Popen, cond, what: str, timeout: float = START_S) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"hbvs ended (status {proc.returncode}) before {what}: {err.decode()}")
        if time.monotonic() > end:
            proc.kill()
            pytest.fail(f"no {what} within {timeout:g} s")
        time.sleep(0.01)


def _signal(proc: subprocess.Popen, sig: int) -> tuple[float, str, str]:
    """Send ``sig``; the time it was sent, and the process's stdout and stderr once it ended."""
    sent = time.monotonic()
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=EXIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"hbvs did not end within {EXIT_S:g} s of the signal: {err.decode()}")
    return sent, out.decode(), err.decode()


def _check_stopped(robot: SimulatedEpuck, sent: float) -> None:
    """The stop arrived within STOP_WITHIN_S of the signal and nothing moved the robot after."""
    stops = [t for t in robot.stop_times() if t >= sent]
    assert stops, f"no stop after the signal; last requests {robot.received[-5:]}"
    assert stops[0] - sent <= STOP_WITHIN_S, f"the stop came {stops[0] - sent:.3f} s after"
    moves = [
        r
        for t, r in list(robot.log)
        if t >= stops[0] and r[:1] in (b"D", b"\xbc") and not SimulatedEpuck.is_stop(r)
    ]
    assert moves == [], f"the robot was driven after the stop: {moves}"
    assert robot.speed == (0, 0)


def _last_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip()]
    return lines[-1]


@pytest.mark.parametrize("protocol", ["ascii", "binary"])
@pytest.mark.parametrize("sig", SIGNALS, ids=[s.name for s in SIGNALS])
def test_a_stop_signal_stops_hbvs_run_and_finishes_its_folder(tmp_path, world, protocol, sig):
    d, renderer = world
    with (
        SimulatedEpuck(start=Pose.from_degrees(0.12, -0.40, 20)) as robot,
        MjpegServer(lambda: renderer.render(robot.pose), fps=25) as cam,
    ):
        args = ["run", "--camera", cam.url, "--robot", f"epuck:{robot.port}"]
        args += ["--protocol", protocol, "--target", str(d / "target.png")]
        args += ["--calibration", str(d / "camera.yaml"), "--rate", "5", "--duration", "90"]
        proc = _hbvs([*args, "--out", str(tmp_path / "run"), "--json"], tmp_path)
        _wait_for(proc, lambda: robot.speed != (0, 0), "a wheel command")
        _wait_for(proc, lambda: len(robot.received) >= 6, "a few more requests")
        sent, out, err = _signal(proc, sig)
        _check_stopped(robot, sent)
    assert proc.returncode == 128 + sig
    assert _last_line(err).startswith(f"hbvs run: interrupted by {sig.name}")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary == json.loads(out)
    assert summary["stop_reason"] == "interrupted" and summary["signal"] == sig.name
    assert summary["robot_stop"] == "confirmed"
    assert sig.name in summary["message"]
    assert len(read_log(tmp_path / "run" / "log.csv")["step"]) == summary["iterations"] > 0


@pytest.mark.parametrize("protocol", ["ascii", "binary"])
@pytest.mark.parametrize("sig", SIGNALS, ids=[s.name for s in SIGNALS])
def test_a_stop_signal_stops_hbvs_drive_in_its_sleep(tmp_path, protocol, sig):
    with SimulatedEpuck() as robot:
        args = ["drive", "--robot", f"epuck:{robot.port}", "--protocol", protocol]
        proc = _hbvs([*args, "--v", "0.05", "--seconds", "60"], tmp_path)
        _wait_for(proc, lambda: robot.speed != (0, 0), "a wheel command")
        _wait_for(proc, lambda: len(robot.received) >= 2, "the speed read back")
        time.sleep(0.2)  # in its sleep now
        sent, out, err = _signal(proc, sig)
        _check_stopped(robot, sent)
    assert proc.returncode == 128 + sig
    assert [line for line in err.splitlines() if line.strip()] == [
        _last_line(err)
    ]  # exactly one line
    assert _last_line(err).startswith(f"hbvs drive: interrupted by {sig.name}")
    assert "stopped" not in out  # the command did not pretend to finish


def test_a_signal_during_set_up_stops_the_robot_while_the_camera_still_opens(tmp_path, world):
    """The camera takes 3 s to send its first frame: the signal comes while ``hbvs run`` waits
    for it (inside OpenCV, outside the loop); the robot is stopped at once all the same, and the
    command ends with one line and 128 + N, leaving no half-made run folder."""
    d, renderer = world
    asked = threading.Event()

    def slow_first_frame():
        if not asked.is_set():
            asked.set()
            time.sleep(3.0)
        return renderer.render(Pose(0.0, 0.0, 0.0))

    with SimulatedEpuck() as robot, MjpegServer(slow_first_frame, fps=25) as cam:
        args = ["run", "--camera", cam.url, "--robot", f"epuck:{robot.port}"]
        args += ["--target", str(d / "target.png"), "--calibration", str(d / "camera.yaml")]
        proc = _hbvs([*args, "--out", str(tmp_path / "run")], tmp_path)
        _wait_for(proc, asked.is_set, "the camera to be asked for a frame")
        sent, _, err = _signal(proc, signal.SIGTERM)
        _check_stopped(robot, sent)
    assert proc.returncode == 128 + signal.SIGTERM
    assert [line for line in err.splitlines() if line.strip()] == [
        "hbvs run: interrupted by SIGTERM"
    ]
    assert not (tmp_path / "run" / "summary.json").exists()


@pytest.fixture(scope="module")
def big_world(tmp_path_factory):
    """A 3200 x 2400 camera: each frame keeps the front end busy for seconds, inside OpenCV."""
    import cv2
    import numpy as np

    from hbvs.config import resolve_config
    from hbvs.core.camera_files import save_camera
    from hbvs.sim.build import build_camera, build_scene
    from hbvs.sim.render import Renderer, SensorEffects

    d = tmp_path_factory.mktemp("big")
    cfg = resolve_config(overrides={"camera": {"width": 3200, "height": 2400}})
    camera = build_camera(cfg)
    noise = SensorEffects(noise_std=2.0)
    renderer = Renderer(build_scene(cfg).scene, camera, noise, np.random.default_rng(0))
    cv2.imwrite(str(d / "target.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
    save_camera(camera, d / "camera.yaml")
    return d, renderer


def test_the_stop_does_not_wait_for_a_busy_main_thread(tmp_path, big_world):
    """The signal comes while ``hbvs run`` finds the features of a 7.7-megapixel frame (seconds
    in one OpenCV call, where no Python signal handler can run): the stop reaches the robot at
    once all the same, from the thread that waits for signals."""
    d, renderer = big_world
    view = renderer.render(Pose.from_degrees(0.12, -0.40, 20))  # always a fresh frame at hand
    with SimulatedEpuck() as robot, MjpegServer(lambda: view, fps=10) as cam:
        every_frame = tmp_path / "features.toml"  # features found on every frame, not tracked
        every_frame.write_text('[vision]\nfrontend = "features"\n', encoding="utf-8")
        args = ["run", "--camera", cam.url, "--robot", f"epuck:{robot.port}"]
        args += ["--target", str(d / "target.png"), "--calibration", str(d / "camera.yaml")]
        args += ["--config", str(every_frame), "--rate", "5"]
        proc = _hbvs([*args, "--out", str(tmp_path / "run")], tmp_path)
        _wait_for(proc, lambda: robot.speed != (0, 0), "a wheel command")
        # the next frame's features are being found now (seconds in OpenCV); the watchdog
        # would stop the robot only a second after its command
        time.sleep(0.1)
        sent, _, err = _signal(proc, signal.SIGTERM)
        assert "Traceback" not in err
        _check_stopped(robot, sent)
    assert proc.returncode == 128 + signal.SIGTERM
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["stop_reason"] == "interrupted" and summary["signal"] == "SIGTERM"


def test_sigterm_ends_hbvs_simulate_with_its_summary(tmp_path):
    out_dir = tmp_path / "sim"
    proc = _hbvs(["simulate", "--fidelity", "image", "--out", str(out_dir), "--json"], tmp_path)
    log = out_dir / "log.csv"
    _wait_for(proc, lambda: log.exists() and log.read_text().count("\n") >= 4, "three steps")
    _, out, err = _signal(proc, signal.SIGTERM)
    assert proc.returncode == 128 + signal.SIGTERM
    assert _last_line(err) == "hbvs simulate: interrupted by SIGTERM"
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary == json.loads(out)
    assert summary["stop_reason"] == "interrupted" and summary["signal"] == "SIGTERM"
    assert not summary["reached_target"]
    assert len(read_log(log)["step"]) == summary["iterations"] >= 3


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        return [int(p) for p in f.read().split()]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state not in ("Z", "X")  # a zombie is dead, only not yet reaped


@pytest.mark.parametrize("workers", [1, 2])
def test_sigterm_ends_hbvs_sweep_keeping_and_summarising_its_runs(tmp_path, workers):
    out_dir = tmp_path / "sweep"
    args = ["sweep", "--samples", "60", "--workers", str(workers), "--fidelity", "points"]
    proc = _hbvs([*args, "--out", str(out_dir)], tmp_path)
    runs = out_dir / "runs.csv"
    _wait_for(proc, lambda: runs.exists() and runs.read_text().count("\n") >= 3, "two runs")
    pool = _children(proc.pid) if workers > 1 else []
    assert len(pool) == workers if workers > 1 else True
    _, _, err = _signal(proc, signal.SIGTERM)
    assert proc.returncode == 128 + signal.SIGTERM
    line = _last_line(err)
    assert line.startswith("hbvs sweep: interrupted by SIGTERM") and str(out_dir) in line
    summary = json.loads((out_dir / "summary.json").read_text())
    info = summary["sweep"]
    assert info["interrupted"] == "SIGTERM"
    assert 2 <= info["runs"] < info["runs_planned"] == 120
    assert runs.read_text().count("\n") == info["runs"] + 1
    assert sum(c["runs"] for c in summary["controllers"].values()) == info["runs"]
    end = time.monotonic() + 10.0
    while any(_alive(p) for p in pool) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(_alive(p) for p in pool), "a worker outlived the sweep"


def test_sigterm_ends_a_sweep_on_a_dask_cluster_keeping_its_runs(tmp_path):
    from dask.distributed import Client, LocalCluster

    out_dir = tmp_path / "sweep"
    with (
        LocalCluster(
            n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster.scheduler_address) as client,
    ):
        args = ["sweep", "--samples", "60", "--scheduler", cluster.scheduler_address]
        proc = _hbvs([*args, "--fidelity", "points", "--out", str(out_dir)], tmp_path)
        runs = out_dir / "runs.csv"
        _wait_for(proc, lambda: runs.exists() and runs.read_text().count("\n") >= 3, "two runs")
        _, _, err = _signal(proc, signal.SIGTERM)
        end = time.monotonic() + 30.0
        left = None
        while time.monotonic() < end:
            left = client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))
            if left == 0:
                break
            time.sleep(0.1)
        assert left == 0, "the cluster still holds the sweep's tasks"
    assert proc.returncode == 128 + signal.SIGTERM
    assert _last_line(err).startswith("hbvs sweep: interrupted by SIGTERM")
    info = json.loads((out_dir / "summary.json").read_text())["sweep"]
    assert info["interrupted"] == "SIGTERM" and 2 <= info["runs"] < info["runs_planned"]
    assert os.path.getsize(runs) > 0


@pytest.mark.parametrize("workers", [1, 2])
def test_sigterm_ends_hbvs_routes_however_many_workers(tmp_path, workers):
    # in one process each teach and repeat caught the signal, ended its own run, and the study
    # went on to the next: Ctrl-C and SIGTERM were ignored until SIGKILL
    out_dir = tmp_path / "study"
    args = ["routes", "--fidelity", "points", "--workers", str(workers), "--no-figures"]
    args += ["--shapes", "all", "--seeds", "20", "--faults", "none", "--methods", "hbvs"]
    proc = _hbvs([*args, "--out", str(out_dir)], tmp_path)

    def teaching() -> bool:  # a teach under way (its log begun, no route yet) after one done
        folders = [p.parent for p in out_dir.glob("routes/*/log.csv")]
        done = [f for f in folders if (f / "route.json").exists()]
        going = [f for f in folders if f not in done]
        return bool(done) and any(len((f / "log.csv").read_bytes().splitlines()) > 3 for f in going)

    _wait_for(proc, teaching, "a teach under way")
    sent, _, err = _signal(proc, signal.SIGTERM)
    assert time.monotonic() - sent < EXIT_S
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert _last_line(err).startswith("hbvs routes: interrupted by SIGTERM"), err
    assert _last_line(err).endswith(" of 100 routes taught, none of the 100 repeats run"), err
