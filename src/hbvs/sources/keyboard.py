"""Keys pressed in the terminal, read without waiting, with the terminal put back however
the run ends.
"""

from __future__ import annotations

import os
import select
import sys
from types import TracebackType
from typing import IO

from hbvs.core.errors import InputError


class TerminalKeys:
    """Read the keys pressed on a terminal, a character at a time, without echo.

    ``with TerminalKeys() as keys: keys.read()`` gives what was typed since the last read
    (never waits). The terminal's settings are restored on leaving the block.

    Raises
    ------
    InputError
        Standard input is not a terminal (driving by hand needs one).
    """

    def __init__(self, stream: IO[str] | None = None) -> None:
        self.stream = stream or sys.stdin
        if not self.stream.isatty():
            raise InputError(
                "driving by hand reads keys from a terminal, and standard input is not one: "
                "run it in a terminal"
            )
        self.fd = self.stream.fileno()
        self._saved: list | None = None

    def __enter__(self) -> TerminalKeys:
        import termios
        import tty

        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        return self

    def read(self) -> str:
        """The keys typed since the last call ('' for none)."""
        out = []
        while select.select([self.fd], [], [], 0)[0]:
            data = os.read(self.fd, 64)
            if not data:
                break
            out.append(data.decode("utf-8", "replace"))
        return "".join(out)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        import termios

        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None
