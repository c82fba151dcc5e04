"""Progress of long commands on stderr: a bar with the time left on a terminal, lines otherwise.

:class:`Progress` reads the progress lines the library prints (``[7/22] walking ...`` of a
sweep, ``variant 2/13`` of a study, ``reusing 18/22 ...``) and draws one bar from them.
"""

from __future__ import annotations

import re
import sys
import time
from typing import TextIO

_COUNT = re.compile(r"^\[(\d+)/(\d+)\]\s*")  # "[7/22] walking 1.700 m/s: ..." (a sweep)
_STAGE = re.compile(r"\bvariant (\d+)/(\d+)")  # "fidelity variant 2/7: ..."
_REUSED = re.compile(r"^reusing (\d+)/(\d+)")  # "reusing 18/22 finished gaits in ..."
BAR_WIDTH = 24  # characters of the progress bar


class Progress:
    """Progress of a long command on stderr: a bar with the time left on a terminal, plain
    lines otherwise (a log file, a pipe, a notebook).

    :meth:`line` takes the library's progress lines: ``[k/n] ...`` (a sweep's points) move
    the bar, everything else is printed as it is. A command of several sweeps in a row
    (``stages``: fidelity variants, c_P values) gives one estimate over all of them; a stage
    starts at a ``variant k/n`` or ``reusing`` line or when the count starts again.
    """

    def __init__(self, label: str, *, stages: int = 1, stream: TextIO | None = None) -> None:
        self.label, self.stages = label, max(stages, 1)
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.started = time.monotonic()
        self.stage, self.base, self.last = -1, 0, (0, 0)  # stage index, reused, last (k, n)
        self.stage_marked = False  # a line said a new stage starts (before its first count)
        self.drawn = False

    def line(self, text: str) -> None:
        """One progress line of the library."""
        count = _COUNT.match(text)
        if count is None:
            self._mark_stage(text)
            self.message(text)
            return
        self.update(int(count[1]), int(count[2]), text[count.end() :])
        if not self.tty or "FAILED" in text:
            self.message(text)

    def update(self, k: int, n: int, detail: str = "") -> None:
        """``k`` of ``n`` items done (of the current stage); redraws the bar on a terminal."""
        restarted = self.stage < 0 or n != self.last[1] or k <= self.last[0]
        if restarted and not self.stage_marked:
            self.stage, self.base = self.stage + 1, 0
        self.stage_marked, self.last = False, (k, n)
        if self.tty:
            self._draw(k, n, detail)

    def message(self, text: str) -> None:
        """A line that stays (on a terminal the bar is drawn again below it on the next update)."""
        self.close()
        print(text, file=self.stream, flush=True)

    def close(self) -> None:
        """Clear the bar's line (before the command's own output)."""
        if self.drawn:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.drawn = False

    def fraction(self, k: int, n: int) -> float:
        """Fraction of the whole command done, in [0, 1], from the stage and its count."""
        inner = (k - self.base) / (n - self.base) if n > self.base else 1.0
        return min((max(self.stage, 0) + inner) / self.stages, 1.0)

    def time_left(self, k: int, n: int) -> float | None:
        """Estimated time left [s] at the mean rate so far (None before the first item)."""
        done = self.fraction(k, n)
        if done <= 0.0:
            return None
        return (time.monotonic() - self.started) * (1.0 - done) / done

    def _mark_stage(self, text: str) -> None:
        """A ``variant k/n`` line sets the stage; a ``reusing r/n`` line starts one (r done)."""
        stage, reused = _STAGE.search(text), _REUSED.match(text)
        if stage:
            self.stage, self.base, self.stage_marked = int(stage[1]) - 1, 0, True
        if reused:
            if not self.stage_marked:
                self.stage += 1
            self.base, self.stage_marked = int(reused[1]), True
            self.last = (int(reused[1]), int(reused[2]))

    def _draw(self, k: int, n: int, detail: str) -> None:
        done = self.fraction(k, n)
        filled = round(BAR_WIDTH * done)
        left = self.time_left(k, n)
        eta = "" if left is None else f", about {clock(left)} left"
        stage = f" {self.stage + 1}/{self.stages}" if self.stages > 1 else ""
        bar = "#" * filled + "." * (BAR_WIDTH - filled)
        elapsed = clock(time.monotonic() - self.started)
        what = detail.split(":")[0][:40]
        self.stream.write(f"\r\x1b[K{self.label}{stage} [{bar}] {k}/{n} {elapsed}{eta}  {what}")
        self.stream.flush()
        self.drawn = True


def clock(seconds: float) -> str:
    """``m:ss`` (or ``h:mm:ss``) of a duration [s]."""
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


class Meter:
    """The share done of one task of unknown length (a build) on stderr: a bar redrawn on a
    terminal, a line every :attr:`every` seconds otherwise (a log), each with the time left
    at the mean rate so far; never :attr:`every` seconds without output."""

    def __init__(self, label: str, *, stream: TextIO | None = None, every: float = 1.5) -> None:
        self.label, self.every = label, every
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.started = time.monotonic()
        self.shown = -float("inf")  # when the last line was written
        self.drawn = False

    def update(self, done: float) -> None:
        """``done`` in [0, 1]: redraw the bar (terminal) or write a line when one is due."""
        now = time.monotonic()
        if not self.tty and now - self.shown < self.every:
            return
        self.shown = now
        elapsed = now - self.started
        left = "" if done <= 0 else f", about {clock(elapsed * (1 - done) / done)} left"
        text = f"{self.label}: {100 * done:.0f} % in {clock(elapsed)}{left}"
        if self.tty:
            self.stream.write(f"\r\x1b[K{text}")
            self.drawn = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def sleep(self) -> None:
        """Wait a little before the next look (0.1 s)."""
        time.sleep(0.1)

    def close(self) -> None:
        """End the bar's line (terminal)."""
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False
