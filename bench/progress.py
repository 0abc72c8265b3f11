"""A progress line for long commands (benchmarks, recording), on stderr and only when
stderr is a terminal: piped or captured output stays clean.

    with Progress("table2", total=len(episodes)) as bar:
        for episode in episodes:
            ...
            bar.advance(detail=f"{episode.name}")

Without ``total`` it counts up (``recording  1234 messages ...``). The line is redrawn at
most every ``min_interval_s`` [s] of wall time, and cleared when the bar closes.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

BAR_WIDTH = 24


def format_line(
    label: str, done: float, total: float | None, unit: str, detail: str, elapsed_s: float
) -> str:
    """The text of the progress line (pure, for tests)."""
    if total is not None and total > 0:
        fraction = min(1.0, max(0.0, done / total))
        filled = round(fraction * BAR_WIDTH)
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        eta = f", eta {elapsed_s * (1 - fraction) / fraction:.0f} s" if 0 < fraction < 1 else ""
        core = f"{label} [{bar}] {done:g}/{total:g} {unit} ({100 * fraction:.0f} %{eta})"
    else:
        core = f"{label} {done:g} {unit}, {elapsed_s:.1f} s"
    return f"{core}  {detail}" if detail else core


class Progress:
    """A progress line (see the module docstring). ``enabled`` defaults to whether
    ``stream`` is a terminal."""

    def __init__(
        self,
        label: str,
        *,
        total: float | None = None,
        unit: str = "",
        stream: TextIO | None = None,
        enabled: bool | None = None,
        min_interval_s: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.label = label
        self.total = total
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self._isatty() if enabled is None else enabled
        self.min_interval_s = min_interval_s
        self.clock = clock
        self.done = 0.0
        self.detail = ""
        self._start = clock()
        self._drawn_at: float | None = None
        self._width = 0

    def _isatty(self) -> bool:
        isatty = getattr(self.stream, "isatty", None)
        try:
            return bool(isatty and isatty())
        except ValueError:  # a closed stream
            return False

    def advance(self, n: float = 1, detail: str | None = None) -> None:
        self.update(self.done + n, detail)

    def update(self, done: float, detail: str | None = None) -> None:
        """Set the amount done (and the detail text); redraw if it is time."""
        self.done = done
        if detail is not None:
            self.detail = detail
        if not self.enabled:
            return
        now = self.clock()
        if self._drawn_at is not None and now - self._drawn_at < self.min_interval_s:
            return
        self._draw(now)

    def _draw(self, now: float) -> None:
        line = format_line(
            self.label, self.done, self.total, self.unit, self.detail, now - self._start
        )
        pad = max(0, self._width - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._width = len(line)
        self._drawn_at = now

    def close(self) -> None:
        """Clear the line."""
        if self.enabled and self._drawn_at is not None:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
        self._drawn_at = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
