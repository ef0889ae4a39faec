"""Every configuration key is read by the code: no key that does nothing, documented as if it did.

The check is static: a key counts as read when some module of ``hbvs`` loads an attribute of
its name (``params.creep_gain``) or asks ``getattr`` for it by a literal name. Its declaration
(``creep_gain: float = Field(...)``) is not a read. A key whose name some other object also
has may pass unread; one whose name appears nowhere fails. A key read and then overwritten
before use is beyond it.
"""

from __future__ import annotations

import ast
import functools
import typing
from collections.abc import Iterator

from pydantic import BaseModel, Field

from hbvs.config.model import SimConfig
from hbvs.core.params import Params

from ..support import ROOT

SRC = ROOT / "src" / "hbvs"


def _models(annotation: object) -> Iterator[type[BaseModel]]:
    """The models an annotation holds (``Model``, ``Model | None``, ``tuple[Model, ...]``)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for arg in typing.get_args(annotation):
        yield from _models(arg)


def _keys(model: type[BaseModel], prefix: str = "") -> Iterator[tuple[str, str]]:
    """``(dotted key, field name)`` of every field of ``model`` and of the models it nests."""
    for name, info in model.model_fields.items():
        yield prefix + name, name
        for sub in _models(info.annotation):
            yield from _keys(sub, f"{prefix}{name}.")


@functools.cache
def _names_read() -> frozenset[str]:
    """Attribute names the package's code loads, and names it asks ``getattr`` for."""
    names: set[str] = set()
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
                names.add(node.attr)
            elif (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("getattr", "hasattr")
                and len(node.args) >= 2
                and isinstance(node.args[1], ast.Constant)
                and isinstance(node.args[1].value, str)
            ):
                names.add(node.args[1].value)
    return frozenset(names)


def _unread(model: type[BaseModel]) -> list[str]:
    read = _names_read()
    return [key for key, name in _keys(model) if name not in read]


def test_every_configuration_key_is_read_by_the_code():
    unread = _unread(SimConfig)
    assert not unread, f"keys read nowhere in src/hbvs (wire or remove them): {unread}"


def test_a_key_read_nowhere_fails_the_check():
    """The check is not vacuous: a configuration with one more, unused, key fails it."""

    class Probe(Params):
        """A table whose key no code reads."""

        never_read_by_hbvs_m: float = Field(1.0, description="does nothing")

    class WithProbe(SimConfig):
        probe_table: Probe = Probe()

    assert _unread(WithProbe) == ["probe_table", "probe_table.never_read_by_hbvs_m"]


def test_the_walk_reaches_nested_tables():
    keys = {key for key, _ in _keys(SimConfig)}
    assert {"controller.fov_homing.endgame.creep_gain", "scene.room.back_m"} <= keys
