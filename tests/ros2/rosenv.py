"""The ROS 2 test environment: a virtual environment with rclpy, apart from hbvs's own.

The closed-loop tests run a simulated robot node and ``hbvs`` with this environment's Python,
hbvs imported from this source tree (``PYTHONPATH=src``). It holds the packages of
``requirements.txt`` beside this file and hbvs's runtime dependencies (read from
``pyproject.toml``), installed with pip from the package registry.

- ``HBVS_ROS_PYTHON`` set: that interpreter is used as it is (``.ci/run`` builds one up front).
- Otherwise the environment is built once into ``$HBVS_ROS_CACHE`` (default
  ``~/.cache/hbvs``), in a folder named after a hash of what it holds, and reused.

``python tests/ros2/rosenv.py DIR`` builds it in DIR and prints its Python.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: The ROS 2 packages (pinned).
REQUIREMENTS = HERE / "requirements.txt"


def requirements() -> list[str]:
    """What the environment holds: the ROS 2 pins and hbvs's runtime dependencies."""
    ros = [
        line.strip()
        for line in REQUIREMENTS.read_text(encoding="utf-8").splitlines()
        if line.strip() and not line.startswith("#")
    ]
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return ros + list(meta["project"]["dependencies"])


def key() -> str:
    """A short hash of the requirements and the Python version."""
    text = "\n".join([sys.version.split()[0], *requirements()])
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def build(folder: Path) -> Path:
    """Build the environment in ``folder`` (once: a marker says it is complete, with what it
    holds; other requirements rebuild it); its Python.
    """
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    python = folder / "bin" / "python"
    marker = folder / ".complete"
    with open(folder.parent / f".{folder.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one build at a time; the others wait and reuse it
        wanted = "\n".join(requirements()) + "\n"
        if marker.is_file() and marker.read_text(encoding="utf-8") == wanted:
            return python
        venv.EnvBuilder(with_pip=True, clear=True).create(folder)
        cmd = [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
        res = subprocess.run([*cmd, *requirements()], capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"building the ROS 2 test environment failed:\n{res.stderr}")
        marker.write_text(wanted, encoding="utf-8")
    return python


def ros_python() -> Path:
    """The interpreter of the ROS 2 test environment (built when needed)."""
    given = os.environ.get("HBVS_ROS_PYTHON")
    if given:
        if not Path(given).is_file():
            raise RuntimeError(f"HBVS_ROS_PYTHON={given} does not exist")
        return Path(given)
    cache = Path(os.environ.get("HBVS_ROS_CACHE") or Path.home() / ".cache" / "hbvs")
    return build(cache / f"ros2-venv-{key()}")


if __name__ == "__main__":
    print(build(Path(sys.argv[1]).resolve()))
