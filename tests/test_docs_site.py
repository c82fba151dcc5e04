"""The documentation site builds in strict mode (a broken link, a missing page in the nav or
an API reference to a name that does not exist fails), with the notebooks executed in their
short test mode; and the public API type-checks (mypy, the package ships ``py.typed``)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PUBLIC_MODULES = sorted(
    {"planar_biped/__init__.py", "planar_biped/errors.py", "planar_biped/defaults.py"}
    | {
        "planar_biped/" + module.removeprefix("planar_biped.").replace(".", "/") + ".py"
        for module in __import__("planar_biped")._LAZY.values()
        if module != "planar_biped.viz"
    }
    | {"planar_biped/viz/__init__.py"}
)


def _needs(module: str, extra: str) -> None:
    if importlib.util.find_spec(module) is None:
        reason = f"{module} is not installed (pip install '.[{extra}]')"
        if os.environ.get("CI"):
            pytest.fail(f"CI must run this test: {reason}")
        pytest.skip(reason)


@pytest.mark.slow
def test_the_documentation_site_builds_in_strict_mode(tmp_path: Path) -> None:
    _needs("mkdocs", "docs")
    env = {
        **os.environ,
        "PLANAR_BIPED_NOTEBOOK_TEST": "1",
        "MPLBACKEND": "Agg",
        "NO_MKDOCS_2_WARNING": "1",
    }
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-4000:]
    assert (tmp_path / "site" / "api" / "gaits" / "index.html").is_file()
    assert (tmp_path / "site" / "notebooks" / "02_walking" / "index.html").is_file()


def test_the_package_is_typed() -> None:
    assert (ROOT / "planar_biped" / "py.typed").is_file()


@pytest.mark.slow
def test_the_public_api_type_checks() -> None:
    _needs("mypy", "test")
    run = subprocess.run(
        [sys.executable, "-m", "mypy", *PUBLIC_MODULES],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout[-4000:]
