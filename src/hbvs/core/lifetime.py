"""Context-manager lifetimes for what a run opens: a source is closed, a drive stopped, on
leaving its ``with`` block however it is left (``contextlib.ExitStack`` composes them).
"""

from __future__ import annotations

from types import TracebackType
from typing import Self


class _Lifetime:
    """``with thing:`` ends the thing on leaving, by :meth:`_end`."""

    def _end(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._end()


class Closing(_Lifetime):
    """``with source:`` closes the source on leaving (subclasses define ``close``)."""

    def close(self) -> None:
        """Release what is held."""
        raise NotImplementedError

    def _end(self) -> None:
        self.close()


class Stopping(_Lifetime):
    """``with drive:`` stops the robot on leaving (subclasses define ``stop``); the link it
    drives over is its owner's to close.
    """

    def stop(self) -> bool | None:
        """Stop the robot now."""
        raise NotImplementedError

    def _end(self) -> None:
        self.stop()
