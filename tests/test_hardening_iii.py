"""Hardening III (issue 36): outputs that never clobber what they name, a compiled cache that
never fails a run, bounded readers, and a ``simulate`` that checks what a file claims.

Each test reproduces one finding of the issue's probe and failed before its fix. The tests that
use signals, threads, processes or timing wait for events, never for fixed delays: they pass
on a loaded machine (run 20 times in a row beside two ``yes > /dev/null``).
"""

from __future__ import annotations

import os
import signal
import stat
import threading
import time
from pathlib import Path

import pytest

from planar_biped.errors import BadInput
from planar_biped.files import atomic_write_text


def _interrupt_when_created(monkeypatch: pytest.MonkeyPatch, send) -> None:
    """``os.open`` of a ``.tmp`` file calls ``send()`` once the file exists, then waits (5 s at
    most) for Python to raise the KeyboardInterrupt: the interrupt lands just after the
    temporary file is made, before the caller has its descriptor."""
    real_open = os.open

    def interrupted(path, flags, *args, **kwargs):
        fd = real_open(path, flags, *args, **kwargs)
        if str(path).endswith(".tmp"):
            os.close(fd)
            send()
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                time.sleep(0.001)  # the interrupt is raised here, at the next instruction
        return fd

    monkeypatch.setattr(os, "open", interrupted)


def test_an_interrupt_taken_by_another_thread_leaves_no_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ctrl_c_raises: None
) -> None:
    """The flaky test's cause: a process-directed SIGINT is taken by whichever thread does not
    block it (a BLAS or pytest-xdist thread), so a mask set in the writing thread does not hold
    it back. Delivered to another thread here on purpose: the .tmp is still removed."""
    target = tmp_path / "sweep.csv"
    target.write_text("old")
    stop = threading.Event()
    helper = threading.Thread(target=stop.wait, daemon=True)
    helper.start()
    try:
        _interrupt_when_created(
            monkeypatch, lambda: signal.pthread_kill(helper.ident, signal.SIGINT)
        )
        with pytest.raises(KeyboardInterrupt):
            atomic_write_text(target, "new")
    finally:
        monkeypatch.undo()
        stop.set()
        helper.join()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv"]
    assert target.read_text() == "old"


# ---- outputs: what the path names decides how it is written --------------------------------


def test_a_character_device_is_written_into_not_replaced(tmp_path: Path) -> None:
    """--out /dev/null once turned /dev/null into a regular file (for root): a private null
    device here, which must stay a device."""
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    null = tmp_path / "null"
    os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    assert atomic_write_text(null, "gait") == null
    assert stat.S_ISCHR(null.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


def test_a_fifo_with_a_reader_gets_the_bytes_and_stays_a_fifo(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    deadline = time.monotonic() + 30
    while True:  # the reader's open blocks until a writer comes: retry until it is there
        try:
            atomic_write_text(fifo, "through the pipe")
            break
        except BadInput:
            assert time.monotonic() < deadline, "the reader never opened the FIFO"
            time.sleep(0.01)
    reader.join(30)
    assert got == [b"through the pipe"]
    assert stat.S_ISFIFO(fifo.stat().st_mode)


def test_a_fifo_nobody_reads_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(BadInput, match="no reader") as caught:
        atomic_write_text(fifo, "nobody listens")
    assert "\n" not in str(caught.value)
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_a_symlink_is_written_through(tmp_path: Path) -> None:
    """--out LINK: the link stays, the file it points to gets the new content atomically."""
    real = tmp_path / "real.json"
    real.write_text("old")
    real.chmod(0o640)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == "new"
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "real.json"]


def test_a_dangling_symlink_creates_its_target(tmp_path: Path) -> None:
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "made.json")
    atomic_write_text(link, "new")
    assert link.is_symlink() and (tmp_path / "made.json").read_text() == "new"


@pytest.mark.parametrize("case", ["folder", "below a file", "socket"])
def test_what_cannot_hold_a_file_is_refused_in_one_line(tmp_path: Path, case: str) -> None:
    import socket

    if case == "folder":
        target = tmp_path / "dir"
        target.mkdir()
    elif case == "below a file":
        (tmp_path / "plain").write_text("x")
        target = tmp_path / "plain" / "gait.json"
    else:
        target = tmp_path / "sock"
        server = socket.socket(socket.AF_UNIX)
        server.bind(str(target))
    with pytest.raises(BadInput) as caught:
        atomic_write_text(target, "x")
    assert "\n" not in str(caught.value) and str(target) in str(caught.value)
    if case == "socket":
        assert stat.S_ISSOCK(target.stat().st_mode)
        server.close()


def test_the_cli_refuses_an_output_the_writer_would_refuse_before_any_work(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """``--out`` naming a socket: exit 2 and one line naming the option before any optimizing
    (the check once refused only folders, so the run failed at its end)."""
    import socket

    from planar_biped.cli import main

    target = tmp_path / "sock"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(target))
    try:
        code = main(["optimize", "walking", "--speed", "2", "--out", str(target)])
    finally:
        server.close()
    err = capfd.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert "--out" in err and str(target) in err and "regular file" in err


# ---- inputs: one bounded reader for gait, sequence, mapping and URDF files -----------------


def _readers() -> dict:
    """A reader of each kind of input file, as the commands call it."""
    from planar_biped.gait import load_gait
    from planar_biped.model.mapping import read_mapping
    from planar_biped.model.robot import Robot
    from planar_biped.sequence import load_sequence

    return {
        "gait file": load_gait,
        "sequence file": load_sequence,
        "mapping": read_mapping,
        "URDF": Robot,
    }


def _in_time(call, *args, timeout: float = 60.0) -> tuple[object, BaseException | None, bool]:
    """``call(*args)`` in a thread: its result, its exception (or None), and whether it
    finished before ``timeout`` [s] (a reader blocked on a FIFO never does)."""
    outcome: list[tuple[object, BaseException | None]] = []

    def run() -> None:
        try:
            outcome.append((call(*args), None))
        except BaseException as exc:
            outcome.append((None, exc))

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(timeout)
    result, error = outcome[0] if outcome else (None, None)
    return result, error, not worker.is_alive()


@pytest.mark.parametrize("what", ["gait file", "sequence file", "mapping", "URDF"])
@pytest.mark.parametrize("kind", ["FIFO", "folder", "character device"])
def test_an_input_that_is_not_a_regular_file_is_refused_without_reading_it(
    tmp_path: Path, what: str, kind: str
) -> None:
    """A FIFO as a gait file hung (gait.py read anything that was not a folder) and
    ``/dev/zero`` was read until the kernel killed the run: now one line, before opening."""
    if kind == "FIFO":
        path = tmp_path / "input.urdf"
        os.mkfifo(path)
    elif kind == "folder":
        path = tmp_path / "input.urdf"
        path.mkdir()
    else:
        path = Path("/dev/zero")
    _, error, finished = _in_time(_readers()[what], path)
    if not finished and kind == "FIFO":  # unblock the old reader's open(), then fail
        with open(path, "wb"):
            pass
    assert finished, f"reading {kind} as a {what} did not return"
    assert isinstance(error, BadInput), error
    assert (
        "\n" not in str(error) and str(path) in str(error) and "not a regular file" in str(error)
    ), error


@pytest.mark.parametrize("what", ["gait file", "sequence file", "mapping", "URDF"])
def test_an_input_over_its_stated_size_is_refused_without_reading_it(
    tmp_path: Path, what: str
) -> None:
    from planar_biped.files import INPUT_LIMITS, MIB

    path = tmp_path / "huge.urdf"
    with open(path, "wb") as handle:  # sparse: no disk used, nothing worth reading
        handle.truncate(INPUT_LIMITS[what] + 1)
    with pytest.raises(BadInput) as caught:
        _readers()[what](path)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message
    assert f"{INPUT_LIMITS[what] // MIB} MiB" in message


def test_an_input_at_its_stated_size_is_read(tmp_path: Path) -> None:
    """The limit is a size allowed: a mapping of exactly that many bytes is read (and is
    then refused for what it says, not for its size)."""
    from planar_biped.files import INPUT_LIMITS, read_input

    path = tmp_path / "big.map.json"
    path.write_bytes(b" " * (INPUT_LIMITS["mapping"] - 2) + b"{}")
    assert len(read_input(path, "mapping")) == INPUT_LIMITS["mapping"]


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "{fifo}"],
        ["replay", "{fifo}", "--html", "{tmp}/r.html"],
        ["optimize", "walking", "--speed", "2", "--map", "/dev/zero", "--out", "{tmp}/g.json"],
        ["check-robot", "{fifo}"],
    ],
    ids=["simulate FIFO", "replay FIFO", "--map /dev/zero", "check-robot FIFO"],
)
def test_the_commands_refuse_a_fifo_or_a_device_as_input_in_one_line(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    from planar_biped.cli import main

    fifo = tmp_path / "input.json"
    os.mkfifo(fifo)
    argv = [a.format(fifo=fifo, tmp=tmp_path) for a in argv]
    code, _, finished = _in_time(main, argv)
    if not finished:
        with open(fifo, "wb"):
            pass
    assert finished, f"{argv} did not return"
    err = capfd.readouterr().err.strip()
    assert code == 2, (code, err)
    assert "\n" not in err and "not a regular file" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["input.json"]
