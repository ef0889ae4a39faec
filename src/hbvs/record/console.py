"""What a run shows on the terminal as it goes: a progress bar, or one live status line."""

from __future__ import annotations

import sys
from typing import Any

from hbvs.runtime.step import RunInfo, Step


class ProgressBar:
    """A progress bar on stderr, one tick a step (``tqdm``), up to the run's longest duration.

    Parameters
    ----------
    label : str
        What the bar says it is doing.
    """

    def __init__(self, label: str) -> None:
        self.label = label
        self._bar: Any = None

    def start(self, run: RunInfo) -> None:
        """Open the bar for the run's ``duration_s * rate_hz`` steps."""
        from tqdm import tqdm

        loop = run.config.loop
        total = int(loop.duration_s * loop.rate_hz) + 1
        self._bar = tqdm(total=total, unit="step", desc=self.label, leave=False)

    def step(self, step: Step) -> None:
        """One tick."""
        self._bar.update(1)

    def close(self) -> None:
        """Close the bar."""
        if self._bar is not None:
            self._bar.close()


class StatusLine:
    """One live status line on ``stream`` (stderr): time, step, mean rate so far, the command
    asked for and the controller's status; ended by a newline when the run ends.
    """

    def __init__(self, stream: Any = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self._shown = False

    def start(self, run: RunInfo) -> None:
        """Nothing to do."""

    def step(self, step: Step) -> None:
        """Redraw the line."""
        k, t, command = step.k, step.t, step.command
        rate = f"{k / t:5.1f} Hz" if t > 0 else "    - Hz"
        self.stream.write(
            f"\r t {t:6.1f} s  step {k:5d}  {rate}  v {command.v:+.3f} m/s  "
            f"w {command.w:+.3f} rad/s  {command.status.value:9s} {command.message[:40]:40s}"
        )
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        """End the line, so that what is printed next starts on a line of its own."""
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
