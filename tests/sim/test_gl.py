"""Choosing MuJoCo's offscreen backend: EGL first, OSMesa second, one line when neither."""

from __future__ import annotations

import pytest

from hbvs.core.errors import ConfigError
from hbvs.sim import gl


def test_the_users_backend_wins(monkeypatch):
    monkeypatch.setattr(gl, "_loads", lambda name, soname: False)
    assert gl.choose_backend({"MUJOCO_GL": " OSMesa "}) == "osmesa"


def test_egl_first_then_osmesa(monkeypatch):
    present = {"EGL", "OSMesa"}
    monkeypatch.setattr(gl, "_loads", lambda name, soname: name in present)
    assert gl.choose_backend({}) == "egl"
    present.discard("EGL")
    assert gl.choose_backend({}) == "osmesa"


def test_neither_backend_names_what_to_install(monkeypatch):
    monkeypatch.setattr(gl, "_loads", lambda name, soname: False)
    with pytest.raises(ConfigError) as err:
        gl.choose_backend({})
    message = str(err.value)
    assert "\n" not in message
    assert "libegl1" in message and "libosmesa6" in message and "MUJOCO_GL" in message


def test_a_missing_package_names_the_extra(monkeypatch):
    gl.check_rendering.cache_clear()
    monkeypatch.setattr(gl, "mujoco_available", lambda: False)
    try:
        with pytest.raises(ConfigError, match=r"pip install 'hbvs\[mujoco\]'"):
            gl.check_rendering()
    finally:
        gl.check_rendering.cache_clear()


def test_a_backend_that_fails_is_one_line_naming_it(monkeypatch):
    gl.check_rendering.cache_clear()
    # a backend MuJoCo does not know: the probe's failure comes back as one line
    monkeypatch.setenv("MUJOCO_GL", "nosuchbackend")
    try:
        with pytest.raises(ConfigError) as err:
            gl.check_rendering()
    finally:
        gl.check_rendering.cache_clear()
    assert "\n" not in str(err.value)
    assert "install EGL" in str(err.value)


def test_this_machine_renders():
    # CI installs an offscreen backend (.ci/run): the MuJoCo tests run there, never skip
    gl.check_rendering.cache_clear()
    gl.check_rendering()
