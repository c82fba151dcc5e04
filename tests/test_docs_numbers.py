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


def test_the_readme_quotes_its_headline_c_p_and_table_1_from_blocks(regenerate) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in ("headline", "table1-intro", "table1"):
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


RESULTS_BLOCKS = ("continuation", "relations", "calibration", "clearance")


def test_the_results_prose_quotes_its_numbers_from_blocks(regenerate) -> None:
    """docs/results.md's prose around the figures and Table 1 (the sweep's starts, the
    fidelity range, the walk/run relations, c_P) is generated, not typed."""
    page = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    for name in RESULTS_BLOCKS:
        assert f"<!-- begin generated: {name} -->" in page, name


def test_a_hand_edited_number_in_the_results_prose_is_caught(
    regenerate, tmp_path: Path, monkeypatch
) -> None:
    """One number of docs/results.md's walk/run relations typed anew makes that block stale,
    and only that one."""
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    w_stat = regenerate._row(regenerate._json("sweep.json"), "walking")["metrics"]["w_stat"]
    quoted = f"({w_stat:.4f} > "
    assert quoted in regenerate.BLOCKS["relations"]() and text.count(quoted) == 1
    page = tmp_path / "docs" / "results.md"
    page.parent.mkdir()
    page.write_text(text.replace(quoted, f"({w_stat + 1e-4:.4f} > "), encoding="utf-8")
    monkeypatch.setattr(regenerate, "pages", lambda: [page])
    monkeypatch.setattr(regenerate, "ROOT", tmp_path)
    assert regenerate.stale() == ["docs/results.md: relations"]


def test_a_relation_is_held_or_not_by_the_numbers(regenerate) -> None:
    """The verdicts are computed: a walk that lost less at the impact than the run would hold
    the paper's relation, and one with less static work would not."""
    from planar_biped.paper import PAPER_TABLE1

    sweep = regenerate._json("sweep.json")
    ours = {g: dict(regenerate._row(sweep, g)["metrics"]) for g in ("walking", "running")}
    ours["walking"]["w_imp"] = ours["running"]["w_imp"] / 2
    ours["walking"]["w_stat"] = ours["running"]["w_stat"] / 2
    text = regenerate._relations(ours, PAPER_TABLE1)
    assert "a smaller impact loss (" in text and "lose less at the impact" not in text
    assert "walking does **not** have more static work (" in text
    assert "not held: this point-foot runner" not in text
