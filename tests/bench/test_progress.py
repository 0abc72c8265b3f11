"""The progress line: drawn on a terminal only, throttled, cleared at the end."""

from __future__ import annotations

import io

from bench.progress import Progress, format_line


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_nothing_is_written_when_not_a_terminal() -> None:
    out = io.StringIO()
    with Progress("bench", total=3, stream=out) as bar:
        for _ in range(3):
            bar.advance()
    assert out.getvalue() == "" and bar.done == 3


def test_a_terminal_gets_a_redrawn_line_then_a_clean_one() -> None:
    out = Tty()
    now = [0.0]
    with Progress("table2", total=4, unit="episodes", stream=out, clock=lambda: now[0]) as bar:
        bar.advance(detail="seed 0")
        bar.advance()  # within min_interval_s: not redrawn
        now[0] = 1.0
        bar.advance(detail="seed 2")
    text = out.getvalue()
    assert text.count("\r") == 4  # two draws, then the line blanked and the cursor back
    assert "table2 [" in text and "1/4 episodes" in text and "3/4 episodes" in text
    assert "seed 2" in text and "2/4" not in text
    assert text.endswith("\r")


def test_line_format() -> None:
    assert format_line("x", 5, 10, "s", "", 2.0) == (
        "x [############------------] 5/10 s (50 %, eta 2 s)"
    )
    assert format_line("recording", 12, None, "messages", "1.0 MB", 3.0) == (
        "recording 12 messages, 3.0 s  1.0 MB"
    )
