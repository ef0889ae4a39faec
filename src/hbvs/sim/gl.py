"""Load MuJoCo with an offscreen OpenGL backend: EGL first, OSMesa second.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported, so the choice is
made here, once a process, before that import: the user's ``MUJOCO_GL`` if set, else EGL when
its library loads, else OSMesa. Without either (or without the ``mujoco`` package) the error
is one line that says what to install.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import sys
from types import ModuleType

from hbvs.core.errors import ConfigError

#: What to install when no offscreen backend loads (Debian and Ubuntu package names).
INSTALL_GL = (
    "install EGL (Debian/Ubuntu: apt install libegl1 libgl1-mesa-dri) or OSMesa "
    "(apt install libosmesa6), or set MUJOCO_GL to a backend that works here"
)
INSTALL_MUJOCO = "the MuJoCo world needs the mujoco package: pip install 'hbvs[mujoco]'"

_LIBRARIES = {"egl": ("EGL", "libEGL.so.1"), "osmesa": ("OSMesa", "libOSMesa.so.8")}


def _loads(name: str, soname: str) -> bool:
    """Whether a shared library loads in this process."""
    for candidate in (ctypes.util.find_library(name), soname):
        if not candidate:
            continue
        try:
            ctypes.CDLL(candidate)
        except OSError:
            continue
        return True
    return False


def choose_backend(environ: dict[str, str] | None = None) -> str:
    """The offscreen backend to use: ``MUJOCO_GL`` if set, else ``egl`` or ``osmesa``.

    Raises
    ------
    ConfigError
        Neither library loads (the message names the packages to install).
    """
    env = os.environ if environ is None else environ
    chosen = env.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    for backend, (name, soname) in _LIBRARIES.items():
        if _loads(name, soname):
            return backend
    raise ConfigError(f"MuJoCo cannot render offscreen here (no EGL, no OSMesa): {INSTALL_GL}")


def mujoco_available() -> bool:
    """Whether the ``mujoco`` package is installed (nothing is imported)."""
    import importlib.util

    return importlib.util.find_spec("mujoco") is not None


@functools.cache
def load_mujoco() -> ModuleType:
    """The ``mujoco`` module, imported with an offscreen backend chosen (once a process).

    Raises
    ------
    ConfigError
        The package is missing, or no offscreen backend loads.
    """
    if "mujoco" not in sys.modules:
        if not mujoco_available():
            raise ConfigError(INSTALL_MUJOCO)
        backend = choose_backend()
        os.environ["MUJOCO_GL"] = backend
        if backend in ("egl", "osmesa"):
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    import mujoco

    return mujoco


def open_renderer(model: object, height: int, width: int) -> object:
    """A ``mujoco.Renderer`` of ``model``, or one line saying why the backend failed.

    Raises
    ------
    ConfigError
        The OpenGL context could not be made.
    """
    mujoco = load_mujoco()
    try:
        return mujoco.Renderer(model, height, width)
    except ValueError as exc:  # a size the model's offscreen buffer does not hold
        raise ConfigError(f"MuJoCo cannot render {width}x{height} here: {exc}") from None
    except Exception as exc:  # the backends raise their own types (OpenGL.error, RuntimeError)
        backend = os.environ.get("MUJOCO_GL", "?")
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(
            f"MuJoCo could not open an offscreen {backend} context ({first[:120]}): {INSTALL_GL}"
        ) from None


#: The probe :func:`check_rendering` runs in a child process: a 16 x 16 offscreen context.
_PROBE = """
import sys
from hbvs.core.errors import ConfigError
from hbvs.sim.gl import load_mujoco, open_renderer
try:
    mujoco = load_mujoco()
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><visual><global offwidth="16" offheight="16"/></visual>'
        '<worldbody><geom type="sphere" size="1"/></worldbody></mujoco>'
    )
    open_renderer(model, 16, 16).close()
except ConfigError as exc:
    print(exc, file=sys.stderr)
    sys.exit(3)
"""


@functools.cache
def check_rendering() -> None:
    """Make and drop a tiny offscreen context, once a process, in a child process (an OpenGL
    context in a process that later forks its workers would hang them): the package, the
    backend and the driver all work, or one line says what to install.

    Raises
    ------
    ConfigError
        Any of them is missing.
    """
    import subprocess

    if not mujoco_available():
        raise ConfigError(INSTALL_MUJOCO)
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "MUJOCO_GL": choose_backend()},
        )
    except subprocess.TimeoutExpired:
        raise ConfigError(
            f"MuJoCo's offscreen rendering did not start in 2 min: {INSTALL_GL}"
        ) from None
    if done.returncode != 0:
        lines = [ln for ln in done.stderr.strip().splitlines() if ln.strip()]
        last = lines[-1] if lines else f"exit status {done.returncode}"
        if done.returncode == 3:
            raise ConfigError(last)
        raise ConfigError(f"MuJoCo's offscreen rendering failed here ({last[:120]}): {INSTALL_GL}")
