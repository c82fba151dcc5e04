"""The compiled-kernel cache never fails a run: every failure of the cache folder or the compiler
gives the uncompiled kernels and one line on stderr; a damaged library is never loaded; a
build interrupted by a signal or by its parent's death leaves no compiler and no build folder.

A small kernel (a few operations, built in a fraction of a second) stands for the gait's: what
is checked is which functions a load returns (compiled ``External`` or the uncompiled
``SXFunction``), the lines on stderr and the files in the cache, never timings.
"""

from __future__ import annotations

import errno
import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from planar_biped.nlp import cache, compiled
from planar_biped.nlp.kernel_form import NodeKernel

KERNEL = """
import casadi as ca
from planar_biped.nlp.kernel_form import NodeKernel
u, p = ca.SX.sym("u", 3), ca.SX.sym("p", 1)
rows, terms = ca.sin(u[0]) * p, ca.vertcat(u[1] * u[2], ca.cos(u[0]) + {salt})
kernel = NodeKernel.of("tiny_{salt}", u, p, rows, terms, ["r"], [0.0], [1.0])
"""


def tiny(salt: int = 0) -> NodeKernel:
    """A kernel of a few operations; ``salt`` makes another one (another library)."""
    scope: dict = {}
    exec(KERNEL.format(salt=salt), scope)
    return scope["kernel"]


@pytest.fixture
def folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty cache of this test, builds waited for, the loader's memory of this process
    (notices given, builds given up) forgotten."""
    monkeypatch.setenv("PLANAR_BIPED_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("PLANAR_BIPED_COMPILE", "wait")
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("PLANAR_BIPED_COMPILE_TIMEOUT", raising=False)
    for name in ("_noticed", "_pending", "_given_up"):
        monkeypatch.setattr(compiled, name, set())
    monkeypatch.setattr(compiled, "_builds", [])
    monkeypatch.setattr(compiled, "_functions", {})
    return tmp_path / "cache"


def kinds(kernel: NodeKernel) -> list[str]:
    return [f.class_name() for f in kernel.functions]


def fallback_line(capsys: pytest.CaptureFixture) -> str:
    """The one line on stderr of a load that fell back (the compile's own line aside)."""
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "compiling" not in ln]
    assert len(lines) == 1, lines
    assert lines[0].startswith("planar-biped: ") and lines[0].endswith("using uncompiled kernels")
    return lines[0]


def script(path: Path, body: str) -> str:
    """An executable shell script at ``path`` (a stand-in compiler); returns its path."""
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


def running(marker: str) -> list[int]:
    """The processes whose command line contains ``marker`` (a unique path)."""
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and marker in (entry / "cmdline").read_bytes().decode():
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def builds(folder: Path) -> list[Path]:
    return sorted(folder.glob(".build-*"))


def test_a_library_is_named_by_its_content_hash(folder: Path, capsys) -> None:
    kernel = compiled.load_kernel(tiny())
    assert kinds(kernel) == ["External"] * 3
    (library,) = folder.glob("*.so")
    stem, stated = library.stem.rsplit("-", 1)
    assert stem == compiled.library_stem(tiny().value)
    assert stated == hashlib.sha256(library.read_bytes()).hexdigest()[:32]
    assert builds(folder) == []
    assert "compiling 1 kernel(s) (tiny_0" in capsys.readouterr().err


def test_a_cache_path_below_a_regular_file(folder: Path, tmp_path: Path, monkeypatch, capsys):
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("PLANAR_BIPED_CACHE_DIR", str(tmp_path / "file" / "cache"))
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3
    assert "cannot create the cache folder" in fallback_line(capsys)
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3  # no second line
    assert capsys.readouterr().err == ""


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="needs a folder nobody may write (/sys)")
def test_a_read_only_home_with_a_cold_cache(folder: Path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("PLANAR_BIPED_CACHE_DIR")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", "/sys")  # mkdir fails there, for root too
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3
    assert "cannot create the cache folder /sys/.cache/planar_biped" in fallback_line(capsys)


@pytest.mark.parametrize(
    ("where", "code", "says"),
    [
        ("mkdtemp", errno.EROFS, "Read-only file system"),
        ("write_text", errno.ENOSPC, "No space left on device"),
    ],
)
def test_a_read_only_or_full_cache_folder(folder, monkeypatch, capsys, where, code, says) -> None:
    folder.mkdir(parents=True)

    def refuse(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    if where == "mkdtemp":
        monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    else:
        monkeypatch.setattr(Path, "write_text", refuse)
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3
    assert f"cannot write into the cache folder {folder} ({says})" in fallback_line(capsys)
    assert builds(folder) == []


@pytest.mark.parametrize(
    ("cc", "says"),
    [
        ("/bin/true", "exited 0 without writing"),
        ('"', "is not a command line (No closing quotation)"),
        ("/nonexistent/cc", "no C compiler '/nonexistent/cc' found"),
        ("fail", "cc1: fatal error: No space left on device"),
    ],
)
def test_a_compiler_that_fails(folder, tmp_path, monkeypatch, capsys, cc, says) -> None:
    if cc == "fail":  # a compiler that fails as gcc on a full disk does
        full = "echo 'cc1: fatal error: No space left on device' >&2; exit 1"
        cc = script(tmp_path / "fail", full)
    monkeypatch.setenv("CC", cc)
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3
    assert says in fallback_line(capsys)
    assert list(folder.glob("*.so")) == [] and builds(folder) == []


def test_a_compiler_that_hangs_is_killed(folder, tmp_path, monkeypatch, capsys) -> None:
    """Past PLANAR_BIPED_COMPILE_TIMEOUT the compiler's process group is killed."""
    hang = script(tmp_path / "hang", f"sleep 100 # {tmp_path}")  # its child sleeps
    monkeypatch.setenv("CC", hang)
    monkeypatch.setenv("PLANAR_BIPED_COMPILE_TIMEOUT", "0.5")
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3
    assert "ran over 0.5 s (PLANAR_BIPED_COMPILE_TIMEOUT): killed" in fallback_line(capsys)
    assert running(hang) == [] and builds(folder) == []


def test_a_bad_timeout_setting_is_named(folder, monkeypatch, capsys) -> None:
    monkeypatch.setenv("PLANAR_BIPED_COMPILE_TIMEOUT", "soon")
    assert kinds(compiled.load_kernel(tiny())) == ["SXFunction"] * 3
    assert "PLANAR_BIPED_COMPILE_TIMEOUT='soon' is not a positive" in fallback_line(capsys)


def test_a_truncated_library_is_never_loaded(folder: Path, monkeypatch, capsys) -> None:
    """Truncated under its own name (a copy cut short), it is rebuilt, never opened (an
    opened truncated library ends the process with SIGBUS)."""
    compiled.load_kernel(tiny())
    (library,) = folder.glob("*.so")
    good = library.read_bytes()
    library.write_bytes(good[: len(good) // 2])
    assert not cache.verified(library) and cache.find(library.stem.rsplit("-", 1)[0]) is None
    monkeypatch.setattr(compiled, "_pending", set())
    assert kinds(compiled.load_kernel(tiny())) == ["External"] * 3
    assert library.read_bytes() == good


def test_a_library_with_foreign_code_is_never_loaded(folder: Path, tmp_path: Path) -> None:
    """A library of other code under a genuine library's name (its digest included): its
    constructor, which would run at load, never does; the genuine one is built again."""
    compiled.load_kernel(tiny())
    (library,) = folder.glob("*.so")
    marker = tmp_path / "constructor-ran"
    c_file = tmp_path / "foreign.c"
    c_file.write_text(
        textwrap.dedent(f"""
        #include <stdio.h>
        __attribute__((constructor)) static void run(void) {{
            FILE* f = fopen("{marker}", "w"); if (f) fclose(f); }}
    """)
    )
    subprocess.run(["gcc", "-shared", "-fPIC", str(c_file), "-o", str(library)], check=True)
    compiled._pending.clear()
    assert kinds(compiled.load_kernel(tiny())) == ["External"] * 3
    assert not marker.exists()
    assert cache.verified(library)


def test_stale_build_folders_of_dead_processes_are_removed(folder: Path) -> None:
    gone = subprocess.Popen(["true"])
    gone.wait()
    folder.mkdir(parents=True)
    dead = folder / f".build-{gone.pid}-abc"
    live = folder / f".build-{os.getppid()}-abc"  # pytest's parent: alive
    for path in (dead, live):
        (path / "0").mkdir(parents=True)
        (path / "0" / "stance_node.o").write_bytes(b"\0" * 1000)
    compiled.load_kernel(tiny())
    assert builds(folder) == [live]


LOADER = """
import sys
from planar_biped.nlp.compiled import load_kernel
{kernel}
loaded = load_kernel(kernel)
print([f.class_name() for f in loaded.functions], flush=True)
if sys.argv[1:] == ["hold"]:
    import time
    time.sleep(600)
"""


def start(cache_folder: Path, cc: str, mode: str, *args: str) -> subprocess.Popen:
    """A fresh process loading the small kernel into ``cache_folder`` with compiler ``cc``."""
    env = dict(os.environ, PLANAR_BIPED_CACHE_DIR=str(cache_folder), CC=cc,
               PLANAR_BIPED_COMPILE=mode)  # fmt: skip
    code = LOADER.format(kernel=KERNEL.format(salt=7))
    return subprocess.Popen([sys.executable, "-c", code, *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip


def until(condition, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def compiling(cache_folder: Path) -> bool:
    """A compiler has been started in a build folder (its log file is there)."""
    return any(cache_folder.glob(".build-*/*/*.log"))


def test_sigterm_during_the_first_compile_leaves_nothing(tmp_path: Path) -> None:
    """SIGTERM while the process waits for its first build: the exit status of SIGTERM, the
    compilers killed, no build folder left."""
    slow = script(tmp_path / "slowcc", f"sleep 60 # {tmp_path}")
    process = start(tmp_path / "cache", slow, "wait")
    try:
        until(lambda: compiling(tmp_path / "cache") and running(slow))
        process.send_signal(signal.SIGTERM)
        assert process.wait(30) == -signal.SIGTERM
    finally:
        process.kill()
        process.communicate()
    until(lambda: not running(slow), 5.0)
    assert builds(tmp_path / "cache") == []


def test_builders_that_do_not_answer_a_stop_are_killed_with_their_compilers(
    folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Three builds whose builders do not answer SIGTERM (stopped here with SIGSTOP, as a
    starved or hung one): :func:`cache.stop_all` ends them in seconds together, not 20 s
    each, and their compilers with them (each leads a group of its own: they outlived the
    builder's kill), and removes their folders."""
    slow = script(tmp_path / "slowcc", f"sleep 60 # {tmp_path}")
    monkeypatch.setenv("CC", slow)
    kernels = [tiny(40 + i) for i in range(3)]
    started = [cache.Build([(k.functions, compiled.library_stem(k.value))]) for k in kernels]
    try:
        until(lambda: all(any(b.folder.glob("*/*.log")) for b in started))
        until(lambda: len(running(slow)) >= 3)
        for build in started:
            os.kill(build.process.pid, signal.SIGSTOP)
        begin = time.monotonic()
        cache.stop_all()
        assert time.monotonic() - begin < cache.STOP_WAIT + 3.0
    finally:
        for build in started:
            if build.process.poll() is None:
                os.killpg(build.process.pid, signal.SIGKILL)
    until(lambda: not running(slow), 5.0)
    assert builds(folder) == []


@pytest.mark.skipif(not Path("/proc/self/autogroup").exists(), reason="Linux autogroups")
@pytest.mark.parametrize("group", [True, False])
def test_a_background_build_lowers_its_scheduling_group(folder, tmp_path, monkeypatch, group):
    """A lone process's background build lowers its session's autogroup too (each session
    shares the CPUs equally with the others, whatever its nice: beside the builder's
    compilers the first run's uncompiled solve took twice as long); a pool worker's keeps
    its share (``group`` False: its build serves the points after it)."""
    monkeypatch.setenv("CC", script(tmp_path / "slowcc", f"sleep 60 # {tmp_path}"))
    kernel = tiny(50)
    build = cache.Build([(kernel.functions, compiled.library_stem(kernel.value))], nice=10,
                        group=group)  # fmt: skip
    try:
        until(lambda: any(build.folder.glob("*/*.log")))
        line = Path(f"/proc/{build.process.pid}/autogroup").read_text()
        assert line.split()[-1] == ("10" if group else "0")
    finally:
        build.stop()
    assert builds(folder) == []


def test_a_build_ends_with_its_killed_parent(tmp_path: Path) -> None:
    """SIGKILL to a process whose build runs in the background: its builder notices, kills
    its compilers and removes its folder."""
    slow = script(tmp_path / "slowcc", f"sleep 60 # {tmp_path}")
    process = start(tmp_path / "cache", slow, "background", "hold")
    try:
        assert process.stdout.readline().strip() == str(["SXFunction"] * 3)
        until(lambda: compiling(tmp_path / "cache") and running(slow))
        process.kill()
        process.wait(30)
    finally:
        process.kill()
        process.communicate()
    until(lambda: not running(slow) and not builds(tmp_path / "cache"), 10.0)


def test_a_build_is_finished_after_a_normal_exit(tmp_path: Path) -> None:
    """A process that ends while its build runs says so in one line and leaves the build to
    finish: the library arrives in the cache, the folder goes."""
    slowish = script(tmp_path / "slowish", 'sleep 0.5; exec gcc "$@"')
    process = start(tmp_path / "cache", slowish, "background")
    out, err = process.communicate(timeout=60)
    assert process.returncode == 0 and out.strip() == str(["SXFunction"] * 3)
    assert "finished in the background" in err.splitlines()[-1]
    until(lambda: list((tmp_path / "cache").glob("tiny_7-*.so")) and not running(slowish))
    until(lambda: not builds(tmp_path / "cache"), 10.0)
    (library,) = (tmp_path / "cache").glob("tiny_7-*.so")
    assert cache.verified(library)


def test_a_running_solve_switches_to_the_compiled_kernels(folder, monkeypatch) -> None:
    """In the background mode the kernels come back uncompiled at once; once the build is in
    the cache, :func:`compiled.generation` moves and a new load is compiled."""
    monkeypatch.setenv("PLANAR_BIPED_COMPILE", "background")
    first = compiled.load_kernel(tiny(3))
    assert kinds(first) == ["SXFunction"] * 3
    before = compiled._state["generation"]
    until(lambda: compiled.generation() != before)
    assert kinds(compiled.load_kernel(tiny(3))) == ["External"] * 3
    point = ca.DM([0.3, 0.2, 0.1]), ca.DM([2.0])
    again = compiled.load_kernel(tiny(3))
    for a, b in zip(first.value(*point), again.value(*point), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))  # bit for bit


def test_an_nlp_switches_to_the_compiled_kernels_at_its_next_solve(folder, monkeypatch) -> None:
    """The NLP's first solve runs on the uncompiled kernel while it is built; once the
    library is in the cache the next solve is made again from it, to the same optimum."""
    from planar_biped.nlp.program import NLP

    monkeypatch.setenv("PLANAR_BIPED_COMPILE", "background")
    nlp = NLP(kernel_loader=compiled.load_kernels)
    u = nlp.variable("u", 3, lower=-1.0, upper=1.0)
    terms = nlp.node(tiny(5), u, nlp.parameter("a"))
    nlp.objective = ca.sumsqr(terms - 0.5)
    nlp.build()
    first = nlp.solve(np.full(3, 0.1), {"a": 2.0})
    assert [k.name for k in nlp._uncompiled] == ["tiny_5"]
    before = compiled._state["generation"]
    until(lambda: compiled.generation() != before)
    second = nlp.solve(np.full(3, 0.1), {"a": 2.0})
    assert nlp._uncompiled == []
    assert first.converged and second.converged
    assert np.array_equal(first.x, second.x) and first.iterations == second.iterations
