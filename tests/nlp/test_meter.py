"""The progress of a build on stderr: a line at least every 1.5 s in a log, with the share
done and the time left; a bar redrawn in place on a terminal (issue 35)."""

from __future__ import annotations

import io

from planar_biped import progress
from planar_biped.progress import Meter


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_gets_a_line_when_one_is_due(monkeypatch) -> None:
    now = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    log = io.StringIO()
    meter = Meter("compiling", stream=log, every=1.5)
    for t, done in [(0.0, 0.0), (0.5, 0.1), (1.6, 0.25), (2.0, 0.3), (3.2, 0.5)]:
        now[0] = 100.0 + t
        meter.update(done)
    assert log.getvalue().splitlines() == [
        "compiling: 0 % in 0:00",
        "compiling: 25 % in 0:02, about 0:05 left",  # 1.6 s for a quarter
        "compiling: 50 % in 0:03, about 0:03 left",
    ]


def test_a_terminal_gets_one_bar_redrawn_and_a_newline_at_the_end() -> None:
    screen = Terminal()
    meter = Meter("compiling", stream=screen)
    meter.update(0.2)
    meter.update(0.4)
    meter.close()
    text = screen.getvalue()
    assert text.count("\r\x1b[K") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert "40 %" in text.rsplit("\r", 1)[-1]
