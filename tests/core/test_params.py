"""The settings base: finite numbers only, and one ConfigError line that names the key."""

from __future__ import annotations

import math

import pytest
from pydantic import Field, ValidationError

from hbvs.core.errors import ConfigError
from hbvs.core.params import Params, describe_validation_error


class Gains(Params):
    k: float = Field(1.0, gt=0, le=10)
    pair: tuple[float, float] = (0.0, 0.0)
    many: list[float] = Field(default_factory=list)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", ["k", "pair", "many"])
def test_non_finite_numbers_are_refused_wherever_they_sit(where, bad):
    value = {"k": bad, "pair": (1.0, bad), "many": [0.0, bad]}[where]
    with pytest.raises(ValidationError, match="finite"):
        Gains.model_validate({where: value})


def test_checked_gives_one_line_naming_each_key():
    with pytest.raises(ConfigError) as info:
        Gains.checked({"k": 50.0, "pair": (0.0, math.nan)}, where="gains")
    text = str(info.value)
    assert "\n" not in text
    assert "gains.k: Input should be less than or equal to 10 (got 50.0)" in text
    assert "gains.pair.1: Input should be a finite number (got nan)" in text


def test_checked_returns_the_model_and_values_override_data():
    assert Gains.checked({"k": 2.0}, k=3.0).k == 3.0


def test_long_values_are_cut_in_the_message():
    try:
        Gains.model_validate({"many": ["x" * 500]})
    except ValidationError as exc:
        text = describe_validation_error(exc)
    assert len(text) < 200 and text.endswith("...)")
