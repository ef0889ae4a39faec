"""Any value for any configuration key, and any text for any numeric flag: either it is a
finite value within the key's range, or it is refused with one line."""

from __future__ import annotations

import math
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from hbvs.cli import build_parser
from hbvs.config import SimConfig, resolve_config
from hbvs.core.errors import ConfigError

SETTINGS = settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)


def leaves(model: type[BaseModel], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """The dotted paths of every key of a settings model."""
    out = []
    for name, info in model.model_fields.items():
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += leaves(ann, (*prefix, name))
        else:
            out.append((*prefix, name))
    return out


KEYS = leaves(SimConfig)
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.sampled_from([0, -1, 1, 1e9, -1e9, 1e308, 5e-324, 2**63, 2**64]),
)
VALUES = st.one_of(
    NUMBERS,
    st.booleans(),
    st.text(max_size=8),
    st.lists(NUMBERS, max_size=6),
    st.lists(st.lists(NUMBERS, max_size=4), max_size=3),
)


def nested(path: tuple[str, ...], value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {path[-1]: value}
    for name in reversed(path[:-1]):
        out = {name: out}
    return out


def assert_finite_and_in_range(model: BaseModel, where: str = "") -> None:
    """Every number of a validated configuration is finite and within its field's bounds."""
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        key = f"{where}{name}"
        if isinstance(value, BaseModel):
            assert_finite_and_in_range(value, key + ".")
            continue
        flat = value if isinstance(value, list | tuple) else [value]
        flat = [v for item in flat for v in (item if isinstance(item, list | tuple) else [item])]
        for v in flat:
            if isinstance(v, float):
                assert math.isfinite(v), key
        if isinstance(value, int | float) and not isinstance(value, bool):
            for meta in info.metadata:
                for attr, ok in (
                    ("gt", lambda a, b: a > b),
                    ("ge", lambda a, b: a >= b),
                    ("lt", lambda a, b: a < b),
                    ("le", lambda a, b: a <= b),
                ):
                    bound = getattr(meta, attr, None)
                    if bound is not None:
                        assert ok(value, bound), (key, value, attr, bound)


def check(make_config) -> None:
    try:
        config = make_config()
    except ConfigError as exc:
        text = str(exc)
        assert text and "\n" not in text
        return
    assert_finite_and_in_range(config)


@SETTINGS
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_any_value_of_any_key_in_overrides(key, value):
    check(lambda: resolve_config(overrides=nested(key, value)))


@SETTINGS
@given(key=st.sampled_from(KEYS), value=VALUES, other=st.sampled_from(KEYS), more=VALUES)
def test_any_values_in_a_toml_file(tmp_path, key, value, other, more):
    data = nested(key, value)
    if other[0] not in data:
        data.update(nested(other, more))
    path = tmp_path / "c.toml"
    try:
        path.write_text(tomli_w.dumps(data), encoding="utf-8")
    except (TypeError, ValueError, OverflowError):
        return  # not expressible in TOML (an integer beyond 64 bits)
    check(lambda: resolve_config(path))


#: Every numeric flag of the commands, with a command line it completes.
FLAGS = [
    ("simulate", f"--{flag}")
    for flag in (
        "rate",
        "duration",
        "delay",
        "k13",
        "k33",
        "t1",
        "t2",
        "wall-distance",
        "wall-estimate",
        "noise-h",
        "noise-epipole",
        "seed",
    )
] + [
    ("estimate", "--refine"),
    ("estimate", "--wall-tilt"),
    ("calibrate", "--square"),
    ("capture-target", "--min-features"),
    ("capture-target", "--skip"),
    ("sweep", "--samples"),
    ("sweep", "--seeds"),
    ("sweep", "--seed"),
    ("sweep", "--duration"),
    ("sweep", "--workers"),
    ("replay", "--rate"),
    ("replay", "--duration"),
    ("run", "--rate"),
    ("run", "--duration"),
    ("run", "--baud"),
    ("bench", "--frames"),
    ("bench", "--threads"),
]
REQUIRED = {
    "estimate": ["t.png", "c.png"],
    "calibrate": ["v.png", "--board", "9x6", "--square", "1", "--out", "c.yaml"],
    "capture-target": ["--camera", "0", "--out", "t.png"],
    "replay": ["frames", "--target", "t.png", "--calibration", "c.yaml"],
    "run": ["--camera", "0", "--robot", "dry-run", "--target", "t.png", "--calibration", "c.yaml"],
}
TEXTS = st.one_of(
    NUMBERS.map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet="0123456789.-+eEinfaNx _", max_size=12),
)


@pytest.mark.slow
@SETTINGS
@given(flag=st.sampled_from(FLAGS), text=TEXTS)
def test_any_text_for_any_numeric_flag(flag, text, capsys):
    command, option = flag
    argv = [command, *REQUIRED.get(command, []), f"{option}={text}"]
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        assert exc.code == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        return
    value = getattr(args, option.lstrip("-").replace("-", "_"))
    assert isinstance(value, int | float) and math.isfinite(value), (option, text, value)
    if command == "simulate":  # the flag's value is in the range of the key it sets
        from hbvs.cli.simulate import overrides

        check(lambda: resolve_config(overrides=overrides(args)))


EXTREMES = [math.nan, math.inf, -math.inf, 1e308, -1e308, 10**30, -(10**30)]


def test_every_key_with_every_extreme_value():
    """Not left to chance: each key of the configuration gets each extreme value."""
    for key in KEYS:
        for value in EXTREMES:
            check(lambda key=key, value=value: resolve_config(overrides=nested(key, value)))
