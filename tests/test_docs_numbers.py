"""Numbers quoted in README.md and docs/ are the ones the studies wrote: every generated
block (``<!-- begin generated: NAME -->``) equals what docs/regenerate.py renders from
docs/*.json, and the JSON agrees with the study's own table (docs/table1.md). When this
fails, run ``python docs/regenerate.py --blocks`` (or the whole script after a code change)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def regenerate():
    spec = importlib.util.spec_from_file_location("regenerate", ROOT / "docs" / "regenerate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["regenerate"] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_no_generated_block_is_stale(regenerate) -> None:
    assert regenerate.stale() == []


def test_the_readme_quotes_its_headline_and_table_1_from_blocks(regenerate) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in ("headline", "table1"):
        assert f"<!-- begin generated: {name} -->" in readme, name


def test_a_hand_edited_number_is_caught(regenerate, tmp_path: Path, monkeypatch) -> None:
    """The check itself can fail: one digit changed inside a block makes it stale."""
    page = tmp_path / "README.md"
    body = regenerate.BLOCKS["headline"]()
    edited = body.replace(".", ",", 1)
    begin, end = "<!-- begin generated: headline -->", "<!-- end generated: headline -->"
    page.write_text(f"{begin}\n{edited}{end}\n")
    monkeypatch.setattr(regenerate, "pages", lambda: [page])
    monkeypatch.setattr(regenerate, "ROOT", tmp_path)
    assert regenerate.stale() == ["README.md: headline"]


def test_table_1_of_the_sweep_json_is_the_sweeps_own_table(regenerate) -> None:
    """docs/table1.md (written by the sweep from its gaits) holds the rows the README block
    renders from docs/sweep.json: the two files come from one run."""
    table = (ROOT / "docs" / "table1.md").read_text(encoding="utf-8")
    assert regenerate.table1_block() in table
