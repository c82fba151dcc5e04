"""Hardening III (issue 36), the live viewer: it listens on loopback unless asked otherwise,
and its meshcat server ends with the replay.

Both failed before the fix: the live ``replay`` printed 127.0.0.1 while its server listened
on 0.0.0.0:7000 and [::]:7000, and after SIGTERM to the replay the server kept running and
listening. The replay runs as a process of its own, as a user starts it; the tests wait for
events (its URL line, the server's exit) with deadlines, never for fixed delays.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.gaits import optimal_gait

from planar_biped.gait import save_gait

DEADLINE = 120.0  # [s] for the replay to serve, and for its server to end


@pytest.fixture(scope="module")
def gait_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_gait(optimal_gait("walking", 2.0), tmp_path_factory.mktemp("live") / "g.json")


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _listening(pid: int) -> list[str]:
    """The local addresses "ip:port" of the TCP sockets process ``pid`` listens on."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for table in ("tcp", "tcp6"):
        for row in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            cols = row.split()
            if cols[3] == "0A" and cols[9] in inodes:  # LISTEN
                address, port = cols[1].split(":")
                if table == "tcp":
                    ip = ".".join(str(int(address[i : i + 2], 16)) for i in (6, 4, 2, 0))
                else:
                    ip = "::" if set(address) == {"0"} else address
                out.append(f"{ip}:{int(port, 16)}")
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _serve(gait_file: Path, *extra: str) -> tuple[subprocess.Popen, int]:
    """A live ``replay`` process and its meshcat server's pid, once it says it serves."""
    code = "import sys; from planar_biped.cli import main; sys.exit(main(sys.argv[1:]))"
    replay = subprocess.Popen(
        [sys.executable, "-c", code, "replay", str(gait_file), "--steps", "1", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert replay.stdout is not None
    for line in replay.stdout:  # ends at the replay's exit at the latest
        if line.startswith("replaying "):
            break
    else:
        pytest.fail(f"the replay exited ({replay.wait()}) without serving")
    servers = _children(replay.pid)
    assert len(servers) == 1, servers
    return replay, servers[0]


def _end(replay: subprocess.Popen, server: int) -> None:
    """Clean up what a failing test left running (only the processes it started)."""
    if replay.poll() is None:
        replay.kill()
        replay.wait()
    if _alive(server):
        os.kill(server, signal.SIGKILL)


@pytest.mark.parametrize("host", [None, "0.0.0.0"], ids=["default", "--host 0.0.0.0"])
def test_the_live_viewer_listens_where_it_says(gait_file: Path, host: str | None) -> None:
    extra = () if host is None else ("--host", host)
    replay, server = _serve(gait_file, *extra)
    try:
        addresses = _listening(server)
        assert addresses, "the server listens on nothing"
        wanted = host or "127.0.0.1"
        assert all(a.rsplit(":", 1)[0] == wanted for a in addresses), addresses
    finally:
        _end(replay, server)


def test_the_meshcat_server_ends_with_the_replay_on_sigterm(gait_file: Path) -> None:
    replay, server = _serve(gait_file)
    try:
        replay.send_signal(signal.SIGTERM)
        replay.wait(DEADLINE)
        deadline = time.monotonic() + DEADLINE
        while _alive(server) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(server), "the meshcat server outlived the replay"
    finally:
        _end(replay, server)


def test_a_host_the_server_cannot_listen_on_exits_2_in_one_line(gait_file: Path) -> None:
    code = "import sys; from planar_biped.cli import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run(
        [sys.executable, "-c", code, "replay", str(gait_file), "--host", "192.0.2.1"],
        capture_output=True,
        text=True,
        timeout=DEADLINE,
    )  # 192.0.2.1: TEST-NET-1, an address of no machine here
    assert run.returncode == 2, run.stderr[-800:]
    line = run.stderr.strip()
    assert "\n" not in line and "--host 192.0.2.1" in line, line
