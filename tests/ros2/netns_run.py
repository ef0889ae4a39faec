"""Run the simulated robot node and ``hbvs`` together in this (private) network namespace.

Started by the tests as ``unshare -n PYTHON netns_run.py SPEC.json`` (``unshare -rn`` when not
root), with the ROS 2 venv's Python. It brings the loopback interface up, refuses to go on if
the namespace has any other interface (no ROS 2 traffic may leave the machine), starts the node,
waits for its first frame, runs ``python -m hbvs ...`` (optionally interrupting it), stops the
node and prints one JSON object: hbvs's exit code, stdout and stderr, when it was interrupted
(``time.monotonic()``), and the node's report.

SPEC.json holds ``node`` (the node's arguments), ``hbvs`` (hbvs's arguments), ``dir`` (a work
folder), and optionally ``interrupt`` (send ``signal``, default SIGINT, to hbvs one second
after the robot got its first non-zero command), ``timeout_s`` and ``env`` (variables set for
both the node and hbvs, e.g. ``FASTDDS_BUILTIN_TRANSPORTS``).
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

NODE = Path(__file__).with_name("sim_robot_node.py")
SIOCGIFFLAGS, SIOCSIFFLAGS, IFF_UP = 0x8913, 0x8914, 0x1


def loopback_up() -> None:
    """Bring ``lo`` up (what ``ip link set lo up`` does), and check it is the only interface."""
    names = [name for _, name in socket.if_nameindex()]
    if names != ["lo"]:
        sys.exit(f"not in a private network namespace (interfaces {names}): use unshare -n")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        request = struct.pack("16sh", b"lo", 0)
        flags = struct.unpack("16sh", fcntl.ioctl(s, SIOCGIFFLAGS, request))[1]
        fcntl.ioctl(s, SIOCSIFFLAGS, struct.pack("16sh", b"lo", flags | IFF_UP))


def wait_ready(node: subprocess.Popen, ready: Path, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while not ready.exists():
        if node.poll() is not None or time.monotonic() > end:
            node.kill()
            _, err = node.communicate()
            sys.exit(f"the simulated robot did not start: {err.decode()[-2000:]}")
        time.sleep(0.05)


def run_hbvs(
    args: list[str], interrupt_when: Path | None, signum: int, timeout_s: float, env: dict
) -> dict:
    hbvs = subprocess.Popen(
        [sys.executable, "-m", "hbvs", *args],
        env={**env, "PYTHONFAULTHANDLER": "1"},  # a hung hbvs tells where (SIGABRT below)
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    interrupted = None
    if interrupt_when is not None:
        end = time.monotonic() + timeout_s
        while not interrupt_when.exists() and hbvs.poll() is None and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(1.0)
        if hbvs.poll() is None:
            interrupted = time.monotonic()
            hbvs.send_signal(signum)
    try:
        out, err = hbvs.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        hbvs.send_signal(signal.SIGABRT)  # faulthandler prints every thread's stack
        try:
            out, err = hbvs.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            hbvs.kill()
            out, err = hbvs.communicate()
        err += "\n(netns_run: hbvs aborted after the timeout; its threads' stacks above)"
    return {"code": hbvs.returncode, "stdout": out, "stderr": err, "interrupted": interrupted}


def main() -> None:
    spec = json.loads(Path(sys.argv[1]).read_text())
    work = Path(spec["dir"])
    loopback_up()
    ready, report, driving = work / "node.ready", work / "node.json", work / "node.driving"
    files = ["--ready", str(ready), "--out", str(report), "--driving", str(driving)]
    env = {**os.environ, **spec.get("env", {})}
    node = subprocess.Popen(
        [sys.executable, str(NODE), *spec["node"], *files],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        wait_ready(node, ready, 120.0)
        interrupt = driving if spec.get("interrupt") else None
        signum = int(spec.get("signal", signal.SIGINT))
        result = run_hbvs(spec["hbvs"], interrupt, signum, spec.get("timeout_s", 240), env)
    finally:
        node.send_signal(signal.SIGTERM)
        try:
            _, node_err = node.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            node.kill()
            _, node_err = node.communicate()
    result["node_code"] = node.returncode
    result["node_stderr"] = node_err.decode()[-4000:]
    result["node"] = json.loads(report.read_text()) if report.exists() else None
    print(json.dumps(result))


if __name__ == "__main__":
    main()
