"""SIGTERM of a study whose workers are busy: it ends in seconds with status 143 and leaves
nothing behind (issue 36).

In a CI run a sweep given SIGTERM while its workers compiled their kernels in the background
did not end within 60 s. Two causes, each with its test: a worker stopped while it sent a
result (a gait is 200 kB, a pipe holds 64) left half a message in the pool's result pipe,
and the pool's thread, and with it the interpreter's exit, waited for the rest for ever; and
a worker's builders were stopped one after the other, each given 20 s before its kill
(tests/nlp/test_cache_hardening.py has that one).
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LINUX = sys.platform.startswith("linux")


def half_sent(marker: str) -> None:
    """A pool worker's task that sends the header of a 1000-byte result and no more, then
    waits to be stopped: a worker stopped in the middle of sending its result."""
    queue = sys._getframe(1).f_locals["result_queue"]  # concurrent.futures' _process_worker
    queue._writer._send(struct.pack("!i", 1000))
    Path(marker).touch()
    time.sleep(600)


HALF_SENT = """
import sys, time
from pathlib import Path
from test_hardening_signals import half_sent
from planar_biped.study.executor import Executor

if __name__ == "__main__":
    marker = Path(sys.argv[1])
    executor = Executor(2, None)
    executor.submit(half_sent, str(marker))
    while not marker.exists():
        time.sleep(0.02)
    executor.close(stop=True)
"""


def _env(**extra: str) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(REPO / "tests")])}
    env.pop("PLANAR_BIPED_DEBUG", None)
    env.pop("PLANAR_BIPED_COMPILE", None)
    return {**env, **extra}


def test_a_worker_stopped_while_it_sends_its_result_does_not_hold_the_exit(
    tmp_path: Path,
) -> None:
    """Stopped (as on SIGTERM) with half a result in the pipe, the process still ends: on
    main it waited for the rest of the message for ever."""
    script = tmp_path / "half_sent.py"
    script.write_text(HALF_SENT)
    process = subprocess.Popen([sys.executable, str(script), str(tmp_path / "sending")],
                               env=_env(), stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        _, err = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail("the process did not end within 60 s of its executor's stop")
    assert process.returncode == 0, err


def _of_run(marker: str) -> list[int]:
    """The live processes whose environment holds ``marker`` (the run's cache folder: the
    sweep, its workers, their builders and compilers inherit it)."""
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            if not entry.name.isdigit() or marker.encode() not in (entry / "environ").read_bytes():
                continue
            if (entry / "stat").read_text().rsplit(") ", 1)[1][0] != "Z":
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def _compilers(cc: Path) -> bool:
    """A stand-in compiler ``cc`` runs (its command line names it)."""
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and str(cc) in (entry / "cmdline").read_bytes().decode():
                return True
        except OSError:
            continue
    return False


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="Linux process tree")
def test_sigterm_of_a_cold_cache_sweep_whose_workers_compile_exits_promptly(
    tmp_path: Path,
) -> None:
    """An empty cache, the kernels built in the background (a compiler that takes 30 s more
    than gcc, so that the builds still run as the first gaits come): SIGTERM once a first
    gait is written ends the sweep in seconds, with 143, no process and no build folder left."""
    cache = tmp_path / "cache"
    cc = tmp_path / "slowcc"
    cc.write_text('#!/bin/sh\nsleep 30\nexec gcc "$@"\n')
    cc.chmod(0o755)
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "planar_biped.cli", "sweep", "--speeds", "1.0:2.6:0.05",
           "--gaits", "walking", "--jobs", "2", "--out", str(out)]  # fmt: skip
    env = _env(PLANAR_BIPED_CACHE_DIR=str(cache), CC=str(cc))
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            if list((out / "gaits").glob("walking_*.json")) and _compilers(cc):
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        assert _compilers(cc), "no gait and build at once within 300 s"
        start = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        assert time.monotonic() - start < 15.0
        assert proc.returncode == 128 + signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    deadline = time.monotonic() + 5.0
    while _of_run(str(cache)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _of_run(str(cache)) == []
    assert sorted(cache.glob(".build-*")) == []
