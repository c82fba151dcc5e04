"""Shared fixtures of the test suite; helpers live in the ``support`` package beside it.

The test folders mirror the package's layers: ``model/``, ``hzd/``, ``gaits/``, ``study/``, and
the top-level modules here.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest
from support.states import HUMAN_URDF

from planar_biped.model.robot import Robot, load_robot


@pytest.fixture(scope="session", autouse=True)
def kernel_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Compiled kernels go to a cache of the test session, never the user's (subprocesses of
    the tests inherit it)."""
    folder = tmp_path_factory.mktemp("kernel_cache")
    os.environ["PLANAR_BIPED_CACHE_DIR"] = str(folder)
    return folder


@pytest.fixture(scope="session")
def human_urdf() -> Path:
    """Path of the shipped 80 kg / 1.8 m human five-link URDF."""
    return HUMAN_URDF


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The human five-link model, loaded once (its pin.Data is scratch space, reused freely)."""
    return load_robot("human_five_link")


@pytest.fixture
def ctrl_c_raises() -> Iterator[None]:
    """Ctrl-C raises KeyboardInterrupt during the test, as in a terminal. A suite started as a
    background job of a non-interactive shell (``pytest ... &`` in a script) inherits SIGINT
    ignored, and Python then leaves it ignored: a test that sends itself SIGINT would wait
    for an interrupt that never comes."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
