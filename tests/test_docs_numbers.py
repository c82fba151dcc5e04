"""Numbers quoted in README.md and docs/ are the ones the studies wrote: every generated
block (``<!-- begin generated: NAME -->``) equals what docs/regenerate.py renders from
docs/*.json, and the JSON agrees with the study's own table (docs/table1.md). When this
fails, run ``python docs/regenerate.py --blocks`` (or the whole script after a code change)."""

from __future__ import annotations

import importlib.util
import json
import re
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


CONVERGENCE_BLOCKS = ("convergence-questions", "convergence-standing", "convergence-limit")


def _docs_copy(tmp_path: Path, limit: dict | None = None) -> Path:
    """A docs folder with today's sweep.json and convergence.json, the latter's collocation
    entry updated by ``limit``."""
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "sweep.json").write_text((ROOT / "docs" / "sweep.json").read_text("utf-8"), "utf-8")
    doc = json.loads((ROOT / "docs" / "convergence.json").read_text("utf-8"))
    doc["collocation"].update(limit or {})
    (docs / "convergence.json").write_text(json.dumps(doc), "utf-8")
    return docs


def _fabricated_crossing(changes: tuple[float, ...]) -> dict:
    """A finished collocation sweep at the study's speeds crossing at 1.4321 m/s, its points'
    mesh changes ``changes`` (walking's, then running's)."""
    from planar_biped.study.convergence_limit import LIMIT_SPEEDS

    speeds = list(LIMIT_SPEEDS)
    n = len(speeds)
    return {
        "transition": {"speed": 1.4321, "cot": 0.07, "between": [1.4, 1.6]},
        "transition_reason": "",
        "curves": {
            "walking": [[v, 0.05 * v] for v in speeds],
            "running": [[v, 0.02 + 0.036 * v] for v in speeds],
        },
        "mesh_changes": {
            "walking": [[v, c] for v, c in zip(speeds, changes[:n], strict=True)],
            "running": [[v, c] for v, c in zip(speeds, changes[n:], strict=True)],
        },
    }


def test_a_collocation_crossing_is_named_in_the_questions_and_the_headline(
    regenerate, tmp_path: Path, monkeypatch
) -> None:
    """With the collocation sweep's transition in convergence.json, the table gets its row
    (speed, bracket, the mesh rule's worst change), and the headline and the page's verdict
    name it instead of "not finished"."""
    from planar_biped.study.convergence_limit import LIMIT_SPEEDS

    changes = (2e-4,) * (2 * len(LIMIT_SPEEDS) - 1) + (4e-4,)
    monkeypatch.setattr(regenerate, "DOCS", _docs_copy(tmp_path, _fabricated_crossing(changes)))
    table = regenerate.BLOCKS["convergence-questions"]()
    row = next(line for line in table.splitlines() if "parametrization-free transition" in line)
    assert "**1.432 m/s**" in row and "between 1.4 and 1.6 m/s" in row
    assert "worst change over the 16 points is 0.04 %, every point within 0.1 %" in row
    headline = regenerate.BLOCKS["headline"]()
    assert "crosses at **1.43 m/s**" in headline and "not finished" not in headline
    standing = " ".join(regenerate.BLOCKS["convergence-standing"]().split())
    assert (
        "parametrization-free number: **1.43 m/s**" in standing
        and "converged in the mesh" in standing
    )
    assert "no crossing yet" not in standing
    limit = " ".join(regenerate.BLOCKS["convergence-limit"]().split())
    assert "crossing is at 1.43 m/s" in limit and "did not finish" in limit  # the variants


def test_a_point_off_the_mesh_rule_is_said(regenerate, tmp_path: Path, monkeypatch) -> None:
    from planar_biped.study.convergence_limit import LIMIT_SPEEDS

    changes = (2e-4,) * (2 * len(LIMIT_SPEEDS) - 1) + (1.4e-3,)
    monkeypatch.setattr(regenerate, "DOCS", _docs_copy(tmp_path, _fabricated_crossing(changes)))
    table = regenerate.BLOCKS["convergence-questions"]()
    assert "is 0.14 %, 15 of the 16 points within 0.1 %" in table
    standing = " ".join(regenerate.BLOCKS["convergence-standing"]().split())
    assert "so it is an estimate" in standing


def test_without_a_collocation_crossing_the_pages_say_why(
    regenerate, tmp_path: Path, monkeypatch
) -> None:
    reason = "not finished in this run (the 14 collocation solves of the crossing)"
    limit = {"transition": None, "transition_reason": reason}
    monkeypatch.setattr(regenerate, "DOCS", _docs_copy(tmp_path, limit))
    assert "parametrization-free transition" not in regenerate.BLOCKS["convergence-questions"]()
    assert f"its crossing: {reason}" in regenerate.BLOCKS["headline"]()
    assert "has no crossing yet" in " ".join(regenerate.BLOCKS["convergence-standing"]().split())


@pytest.mark.parametrize("name", CONVERGENCE_BLOCKS)
def test_a_hand_edited_number_on_the_convergence_page_is_caught(
    regenerate, tmp_path: Path, monkeypatch, name: str
) -> None:
    """The first number with decimals of each of docs/convergence.md's prose blocks, typed
    anew, makes that block stale, and only that one."""
    text = (ROOT / "docs" / "convergence.md").read_text(encoding="utf-8")
    begin, end = f"<!-- begin generated: {name} -->\n", f"<!-- end generated: {name} -->"
    head, rest = text.split(begin)
    body, tail = rest.split(end)
    number = re.search(r"\d+\.\d+", body)
    assert number, name
    digits = number.group()
    edited = digits[:-1] + str((int(digits[-1]) + 1) % 10)
    body = body[: number.start()] + edited + body[number.end() :]
    page = tmp_path / "docs" / "convergence.md"
    page.parent.mkdir()
    page.write_text(head + begin + body + end + tail, encoding="utf-8")
    monkeypatch.setattr(regenerate, "pages", lambda: [page])
    monkeypatch.setattr(regenerate, "ROOT", tmp_path)
    assert regenerate.stale() == [f"docs/convergence.md: {name}"]


def test_the_collocation_table_and_figure_appear_only_with_their_files(
    regenerate, tmp_path: Path, monkeypatch
) -> None:
    """The block links the figure only when docs/collocation_fig3a.png is there (the strict
    site build fails on a link to a missing file)."""
    monkeypatch.setattr(regenerate, "DOCS", tmp_path)
    assert "not computed yet" in regenerate.BLOCKS["collocation_table1"]()
    table = (ROOT / "docs" / "table1.md").read_text(encoding="utf-8")
    (tmp_path / "collocation_table1.md").write_text(table, encoding="utf-8")
    block = regenerate.BLOCKS["collocation_table1"]()
    assert table[table.index("| gait |") :] in block and "collocation_fig3a.png" not in block
    (tmp_path / "collocation_fig3a.png").write_bytes(b"")
    assert "![" in regenerate.BLOCKS["collocation_table1"]()


def test_the_convergence_study_copies_its_collocation_sweep(
    regenerate, tmp_path: Path, monkeypatch
) -> None:
    """The copies' sources may lie in a subfolder of the output; an optional one the run did
    not write removes the docs copy of the last run."""
    study = next(s for s in regenerate.STUDIES if s.name == "convergence")
    assert study.copies["collocation/table1.md"] == "collocation_table1.md"
    assert study.copies["collocation/sweep.json"] == "collocation_sweep.json"
    assert study.copies["collocation/fig3a_cot_vs_speed.png"] == "collocation_fig3a.png"
    out = tmp_path / "out"
    (out / "collocation").mkdir(parents=True)
    (out / "collocation" / "table1.md").write_text("| a |\n", encoding="utf-8")
    target = tmp_path / "docs" / "collocation_table1.md"
    regenerate.copy_output(out, "collocation/table1.md", target, optional=True)
    assert target.read_text(encoding="utf-8") == "| a |\n"
    (out / "collocation" / "table1.md").unlink()
    monkeypatch.setattr(regenerate, "ROOT", tmp_path)
    regenerate.copy_output(out, "collocation/table1.md", target, optional=True)
    assert not target.exists()
    with pytest.raises(FileNotFoundError):
        regenerate.copy_output(out, "collocation/table1.md", target)


MANEUVERS = (
    "walk_to_run",
    "run_to_walk",
    "run_to_walk_two_steps",
    "walk_to_run_slow_fast",
    "run_to_walk_fast_slow",
)


def test_the_maneuver_numbers_are_generated_and_a_hand_edited_one_is_caught(
    regenerate, tmp_path: Path, monkeypatch
) -> None:
    """docs/results.md's transition-maneuver costs and the simulated reproduction are the
    "maneuvers" block rendered from docs/maneuvers.json; one of its numbers typed anew makes
    that block stale, and only that one."""
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    begin, end = "<!-- begin generated: maneuvers -->\n", "<!-- end generated: maneuvers -->"
    head, rest = text.split(begin)
    body, tail = rest.split(end)
    assert body == regenerate.BLOCKS["maneuvers"]()
    doc = regenerate._json("maneuvers.json")
    quoted = f"{doc['walk_to_run']['cot']:.3f}"
    assert body.count(quoted) == 1
    edited = quoted[:-1] + str((int(quoted[-1]) + 1) % 10)
    page = tmp_path / "docs" / "results.md"
    page.parent.mkdir()
    page.write_text(head + begin + body.replace(quoted, edited) + end + tail, encoding="utf-8")
    monkeypatch.setattr(regenerate, "pages", lambda: [page])
    monkeypatch.setattr(regenerate, "ROOT", tmp_path)
    assert regenerate.stale() == ["docs/results.md: maneuvers"]


def test_the_maneuvers_json_holds_converged_finite_numbers_and_its_commands(regenerate) -> None:
    """Every maneuver and gait of docs/maneuvers.json converged with a finite positive cot,
    the simulated steps after the transition met the target orbit, every entry names the
    command it came from, and the maneuver study copies the file into docs/."""
    import math

    doc = regenerate._json("maneuvers.json")
    entries = [*doc["gaits"], *(doc[name] for name in MANEUVERS)]
    for entry in entries:
        assert entry["converged"] is True, entry["command"]
        assert math.isfinite(entry["cot"]) and entry["cot"] > 0, entry["command"]
        assert entry["command"] in doc["commands"]
    assert [doc[name]["steps"] for name in ("run_to_walk", "run_to_walk_two_steps")] == [1, 2]
    sim = doc["simulation"]
    assert sim["command"] in doc["commands"] and sim["matches_target"] and not sim["failure"]
    for key in ("worst_duration_error", "worst_speed_error"):
        assert math.isfinite(sim[key]) and 0 <= sim[key] < 5e-3, key
    study = next(s for s in regenerate.STUDIES if s.name == "maneuver")
    assert study.copies["maneuvers.json"] == "maneuvers.json"
