"""The base of every settings model: unknown keys are errors, numbers are finite, a number is
a number and a switch is ``true`` or ``false`` (no ``"10"`` or ``true`` for a rate), values are
frozen once made.

Every settings model derives from :class:`Params`. Its floats refuse ``nan`` and ``inf``
(``allow_inf_nan=False``), wherever they sit (tuples and lists included); bounds on each field
are the model's own. :meth:`Params.checked` validates a table and turns a failure into one
:class:`~hbvs.core.errors.ConfigError` line that names each offending key.
"""

from __future__ import annotations

from typing import Any, Self

from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from hbvs.core.errors import ConfigError

#: Longest shown value in an error message (characters); longer ones are cut.
SHOWN_VALUE_CHARS = 60


def _shown(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"  # as TOML writes it
    text = repr(value)
    return text if len(text) <= SHOWN_VALUE_CHARS else text[: SHOWN_VALUE_CHARS - 3] + "..."


def describe_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """One line naming each offending key, what is wrong with it, and the value given.

    Parameters
    ----------
    exc : pydantic.ValidationError
        The failure.
    prefix : str
        Dotted path of the table that was validated (``"vision"``), put before each key.
    """
    parts = []
    for err in exc.errors():
        loc = [prefix] if prefix else []
        where = ".".join([*loc, *(str(p) for p in err["loc"])]) or "config"
        msg = " ".join(err["msg"].removeprefix("Value error, ").split())
        given = err.get("input")
        hidden = isinstance(given, dict) or err["type"] == "missing"
        parts.append(f"{where}: {msg}" + ("" if hidden else f" (got {_shown(given)})"))
    return "; ".join(parts)


class Params(BaseModel):
    """A validated, immutable table of settings (a section of the configuration)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _scalar_of_its_own_type(cls, value: Any, info: ValidationInfo) -> Any:
        """Refuse a string or a boolean for a number and anything but a boolean for a switch.

        Pydantic would turn ``rate_hz = true`` into 1.0 Hz and ``enabled = "no"`` into false: a
        typo in a TOML file would then change a run without a word.
        """
        field = cls.model_fields.get(info.field_name or "")
        kind = field.annotation if field is not None else None
        if kind is bool and not isinstance(value, bool):
            raise ValueError("must be true or false")
        if kind in (int, float) and isinstance(value, bool | str):
            raise ValueError("must be a number")
        return value

    @classmethod
    def checked(cls, data: dict[str, Any] | None = None, where: str = "", **values: Any) -> Self:
        """The model of ``data`` (and ``values``), or one :class:`ConfigError` line.

        Parameters
        ----------
        data : dict, optional
            The table to validate.
        where : str
            Dotted name of the table, used in the message (``"vision"``).
        **values
            More keys, laid over ``data``.

        Raises
        ------
        ConfigError
            A key is unknown, or a value is of the wrong type, not finite, or out of range.
        """
        try:
            return cls.model_validate({**(data or {}), **values})
        except ValidationError as exc:
            raise ConfigError(
                "invalid settings: " + describe_validation_error(exc, where)
            ) from None
