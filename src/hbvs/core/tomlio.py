"""TOML files and nested tables: read with one-line errors and bounded size, merge, write.

A configuration file is a few kilobytes with tables three levels deep; :func:`read_toml`
refuses files larger than :data:`MAX_TOML_BYTES` and tables or arrays nested deeper than
:data:`MAX_TOML_DEPTH`, so that no file can make the reader use unbounded memory or recursion.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from hbvs.core.errors import ConfigError

#: Largest configuration file read, bytes (the full default configuration is about 4 KB).
MAX_TOML_BYTES = 256 * 1024
#: Deepest nesting of tables and arrays accepted (the configuration needs 4).
MAX_TOML_DEPTH = 8


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` laid over it, recursively for nested tables."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def nesting_depth(value: Any, limit: int = MAX_TOML_DEPTH) -> int:
    """How deep tables and arrays nest in ``value`` (a scalar is 0); stops counting past
    ``limit`` + 1, so that the walk itself stays bounded.
    """
    if not isinstance(value, dict | list | tuple) or limit < 0:
        return 0
    children = value.values() if isinstance(value, dict) else value
    return 1 + max((nesting_depth(c, limit - 1) for c in children), default=0)


def _parse(path: Path) -> dict[str, Any]:
    if path.exists() and not path.is_dir() and not path.is_file():
        raise ConfigError(f"config path {path} is not a regular file (a device or a pipe?)")
    with path.open("rb") as f:
        data = f.read(MAX_TOML_BYTES + 1)
    if len(data) > MAX_TOML_BYTES:
        raise ConfigError(
            f"config file {path} is larger than {MAX_TOML_BYTES // 1024} KB: is it a "
            "configuration file?"
        )
    return tomllib.loads(data.decode("utf-8"))


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning every failure into a one-line :class:`ConfigError`.

    Raises
    ------
    ConfigError
        The file is missing, a folder, unreadable, too large, not UTF-8, not TOML, or nested
        deeper than :data:`MAX_TOML_DEPTH`.
    """
    if not str(path).strip():
        raise ConfigError("the config path is empty")
    path = Path(path)
    try:
        table = _parse(path)
    except ConfigError:  # _parse's own (a device, too large): a ValueError, kept as it is
        raise
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(f"config path is a folder, not a file: {path}") from None
    except PermissionError:
        raise ConfigError(f"config file is not readable (permission denied): {path}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file is not UTF-8 text: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"config file {path} nests tables or arrays too deeply") from None
    except ValueError as exc:  # an integer beyond Python's digit limit
        raise ConfigError(
            f"config file {path} holds a number too long to read ({exc.args[0].split(':')[0]}): "
            "is it a configuration file?"
        ) from None
    except OSError as exc:
        raise ConfigError(f"cannot read the config file {path}: {exc.strerror or exc}") from None
    if nesting_depth(table) > MAX_TOML_DEPTH:
        raise ConfigError(
            f"config file {path} nests tables or arrays deeper than {MAX_TOML_DEPTH} levels"
        )
    return table


def dump_toml(data: dict[str, Any]) -> str:
    """A nested table as TOML text."""
    return tomli_w.dumps(data)
