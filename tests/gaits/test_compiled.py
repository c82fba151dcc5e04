"""The compiled-kernel cache: reuse across processes, rebuild on change or corruption, fallback;
the compiled sampling functions of the dense check.

Each scenario runs the loader in fresh Python processes (a library is loaded once per process),
with its own cache folder; what is checked is which functions a process ends up with (compiled
``External`` or the uncompiled ``SXFunction``) and the files in the cache, never timings.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from support.states import HUMAN_URDF

LOAD = """
import json, sys
from planar_biped.nlp.compiled import load_kernel
from planar_biped.gaits.stance import stance_kernel
from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
from planar_biped.model.functions import RobotFunctions
from planar_biped.model.robot import Robot
robot = Robot(sys.argv[1])
loaded = load_kernel(stance_kernel(StanceZeroDynamics(RobotFunctions(robot))))
print(json.dumps([f.class_name() for f in loaded.functions]))
"""


def _load(cache: Path, urdf: str | Path = HUMAN_URDF, cc: str | None = None):
    """(class names of the kernel's functions, stderr) from a fresh process."""
    env = dict(os.environ, PLANAR_BIPED_CACHE_DIR=str(cache), PLANAR_BIPED_COMPILE="wait")
    if cc is not None:
        env["CC"] = cc
    out = subprocess.run([sys.executable, "-c", LOAD, str(urdf)], env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def _libraries(cache: Path) -> list[Path]:
    return sorted(cache.glob("*.so"))


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache folder holding the human model's compiled stance kernel."""
    cache = tmp_path_factory.mktemp("cache")
    kinds, _ = _load(cache)
    assert kinds == ["External"] * 3
    assert len(_libraries(cache)) == 1
    return cache


def test_a_second_process_reuses_the_library(built: Path) -> None:
    """Without a compiler the second process still gets compiled functions: from the cache."""
    before = {p: p.stat().st_mtime_ns for p in _libraries(built)}
    kinds, stderr = _load(built, cc="/nonexistent/cc")
    assert kinds == ["External"] * 3
    assert stderr == ""
    assert {p: p.stat().st_mtime_ns for p in _libraries(built)} == before


def test_a_changed_urdf_builds_its_own_library(built: Path, tmp_path: Path) -> None:
    heavier = tmp_path / "heavier.urdf"
    text = HUMAN_URDF.read_text()
    heavier.write_text(text.replace('<mass value="54.24" />', '<mass value="60.0" />', 1))
    assert heavier.read_text() != text
    cache = tmp_path / "cache"
    for library in _libraries(built):  # start from the human model's cache
        cache.mkdir(exist_ok=True)
        (cache / library.name).write_bytes(library.read_bytes())
    kinds, _ = _load(cache, urdf=heavier)
    assert kinds == ["External"] * 3
    assert len(_libraries(cache)) == 2


def test_a_corrupt_library_is_rebuilt(built: Path, tmp_path: Path) -> None:
    """(A truncated one: tests/nlp/test_cache_hardening.py, on a small kernel.)"""
    cache = tmp_path / "cache"
    cache.mkdir()
    (library,) = _libraries(built)
    good = library.read_bytes()
    bad = b"\x7fELF not a library" * 100
    (cache / library.name).write_bytes(bad)
    kinds, _ = _load(cache)
    assert kinds == ["External"] * 3
    assert (cache / library.name).read_bytes() == good


def test_a_library_whose_name_misstates_its_content_is_not_trusted(
    built: Path, tmp_path: Path
) -> None:
    cache = tmp_path / "cache"
    cache.mkdir()
    (library,) = _libraries(built)
    stem = library.stem.rsplit("-", 1)[0]
    (cache / f"{stem}-{'0' * 32}.so").write_bytes(library.read_bytes())
    kinds, _ = _load(cache, cc="/nonexistent/cc")  # so it must rebuild, and cannot
    assert kinds == ["SXFunction"] * 3


def test_without_a_compiler_the_uncompiled_kernel_with_one_notice(tmp_path: Path) -> None:
    kinds, stderr = _load(tmp_path / "cache", cc="/nonexistent/cc")
    assert kinds == ["SXFunction"] * 3
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "no C compiler" in lines[0], lines
    assert lines[0].endswith("using uncompiled kernels")
    assert _libraries(tmp_path / "cache") == []


def test_compiling_can_be_switched_off(
    robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from planar_biped.gaits.stance import stance_kernel
    from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
    from planar_biped.model.functions import RobotFunctions
    from planar_biped.nlp.compiled import load_kernel

    monkeypatch.setenv("PLANAR_BIPED_COMPILE", "0")
    monkeypatch.setenv("PLANAR_BIPED_CACHE_DIR", str(tmp_path / "cache"))
    kernel = stance_kernel(StanceZeroDynamics(RobotFunctions(robot)))
    assert load_kernel(kernel) is kernel
    assert not (tmp_path / "cache").exists()


def test_a_sampling_function_compiles_to_the_same_numbers(
    robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The dense check's stance function, compiled into the cache: the same outputs by name,
    bit for bit, at 40 random phases and Bézier points; a second load reuses the library."""
    import numpy as np

    from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
    from planar_biped.model.functions import RobotFunctions
    from planar_biped.nlp.compiled import load_functions

    monkeypatch.setenv("PLANAR_BIPED_COMPILE", "wait")
    monkeypatch.setenv("PLANAR_BIPED_CACHE_DIR", str(tmp_path / "cache"))
    unit = StanceZeroDynamics(RobotFunctions(robot)).unit
    (fast,) = load_functions([unit])
    assert fast is not unit and fast.name_out() == unit.name_out()
    (library,) = _libraries(tmp_path / "cache")
    rng = np.random.default_rng(7)
    n = 40
    args = [rng.uniform(0, 1, (1, n)), rng.uniform(-0.5, 0.5, (4, 7 * n)), -0.3, 0.3]
    for a, b in zip(unit.map(n)(*args), fast.map(n)(*args), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    before = library.stat().st_mtime_ns
    load_functions([unit])
    assert library.stat().st_mtime_ns == before


def test_without_a_compiler_a_sampling_function_stays_uncompiled(
    robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from planar_biped.hzd.zero_dynamics import StanceZeroDynamics
    from planar_biped.model.functions import RobotFunctions
    from planar_biped.nlp.compiled import load_functions

    monkeypatch.setenv("PLANAR_BIPED_COMPILE", "wait")
    monkeypatch.setenv("PLANAR_BIPED_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    kappas = StanceZeroDynamics(RobotFunctions(robot)).kappas
    assert load_functions([kappas])[0] is kappas
    assert _libraries(tmp_path / "cache") == []
