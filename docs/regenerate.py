"""Regenerate every result that README.md and docs/ show, from the code as it is.

    python docs/regenerate.py            # run every study below, then rewrite the blocks
    python docs/regenerate.py --only sweep,fidelity   # some of the studies, then the blocks
    python docs/regenerate.py --blocks   # only rewrite the generated blocks from docs/*.json
    python docs/regenerate.py --check    # exit 1 when a block differs from its JSON

A *generated block* is the text between ``<!-- begin generated: NAME -->`` and
``<!-- end generated: NAME -->`` in README.md or a page of docs/; :data:`BLOCKS` renders it
from the JSON the studies wrote, so a number quoted in prose is never typed by hand.
``tests/test_docs_numbers.py`` runs ``--check``: it fails when a block is stale.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent


@dataclass(frozen=True)
class Study:
    """One command of the package and the files of its output folder that docs/ shows
    (``{out}``: a fresh temporary folder; ``copies``: output name -> name in docs/)."""

    name: str
    command: list[str]
    copies: dict[str, str] = field(default_factory=dict)


def _same(*names: str) -> dict[str, str]:
    return {n: n for n in names}


CONVERGENCE_COMMAND = "planar-biped convergence --out convergence --speeds 1.0:2.4:0.1 --jobs 2"
STUDIES = [
    Study(
        "sweep",
        ["planar-biped", "sweep", "--out", "{out}", "--jobs", "2"],
        _same(
            "sweep.json",
            "sweep.csv",
            "table1.md",
            "fig3a_cot_vs_speed.png",
            "fig3bc_impact.png",
            "fig4a_walking_parts.png",
            "fig4b_running_parts.png",
        ),
    ),
    Study(
        "fidelity",
        ["planar-biped", "fidelity", "--out", "{out}", "--jobs", "2"],
        _same("fidelity.json", "fidelity.md", "fidelity.png"),
    ),
    Study(
        "transition-vs-cp",
        ["planar-biped", "transition-vs-cp", "--out", "{out}", "--jobs", "2"],
        _same("transition_vs_cp.json", "transition_vs_cp.png"),
    ),
    Study(
        "convergence",
        [*CONVERGENCE_COMMAND.replace("--out convergence", "--out {out}").split()],
        _same(
            "convergence.json", "claims.md", "convergence_transition.png", "convergence_curves.png"
        ),
    ),  # about an hour on two cores
    Study(
        "maneuver",
        [sys.executable, str(DOCS / "maneuver_figure.py"), "{out}"],
        _same("transition_maneuver.png", "replay_walking.png"),
    ),
]


# ---- the generated blocks -------------------------------------------------------------------
def _json(name: str) -> dict:
    return json.loads((DOCS / name).read_text(encoding="utf-8"))


def _row(sweep: dict, gait: str, speed: float = 2.0) -> dict:
    return next(p for p in sweep["gaits"][gait] if abs(p["speed"] - speed) < 1e-9)


def table1_block() -> str:
    """Table 1 at 2 m/s beside the paper's (docs/sweep.json, the default sweep)."""
    from planar_biped.study.results import table1

    sweep = _json("sweep.json")
    gaits = {g: SimpleNamespace(metrics=_row(sweep, g)["metrics"]) for g in ("walking", "running")}
    text = table1(gaits, sweep["c_P"])  # type: ignore[arg-type]
    return "\n".join(line for line in text.splitlines()[4:]) + "\n"


def headline_block() -> str:
    """The transition at the paper's setting (docs/sweep.json) and as the parametrization grows
    (docs/convergence.json: stance degrees, the torque-rate bound, the collocation limit)."""
    sweep = _json("sweep.json")
    settings, transition = sweep["settings"], sweep["transition"]
    walk, run = (_row(sweep, g)["metrics"]["cot"] for g in ("walking", "running"))
    lines = [
        f"At the paper's parametrization (stance Bézier degree {settings['degree']}, flight "
        f"degree {settings.get('flight_degree', 3)}) **running becomes cheaper than walking at "
        f"{transition['speed']:.2f} m/s** (`planar-biped sweep`; at 2 m/s walking costs "
        f"{walk:.4f}, running {run:.4f}); the paper finds 2.05 m/s, humans about 2 m/s."
    ]
    if (DOCS / "convergence.json").is_file():
        lines.append(_converged_sentence(_json("convergence.json")))
    return " ".join(lines) + "\n"


def _converged_sentence(doc: dict) -> str:
    """The transition against the stance degree, and the collocation limit when solved."""
    by_degree = {
        s["degree"]: s
        for s in doc["settings"]
        if s["family"] == "stance degree" and s["transition"]
    }
    top = max(by_degree)
    rich = [by_degree[d]["transition"]["speed"] for d in by_degree if d >= top - 3]
    rate = next(
        (s for s in doc["settings"] if s["family"] == "torque rate" and s["degree"] == top), None
    )
    text = (
        f"The crossing belongs to that parametrization, not to the robot: at stance degrees "
        f"{top - 3}-{top} it lies at **{min(rich):.2f}-{max(rich):.2f} m/s**"
    )
    if rate and rate["transition"]:
        text += (
            f" ({rate['transition']['speed']:.2f} m/s at degree {top} with a "
            f"{rate['max_torque_rate']:.0e}".replace("e+0", "e")
            + " N m/s torque-rate bound)"
        )
    text += f", and it has not converged by degree {top} (`planar-biped convergence`)."
    limit = doc.get("collocation") or {}
    at_2, bezier = limit.get("at_2", {}), by_degree[top]["at_2"]
    costs = [(g, at_2[g]["cot"], 1 - at_2[g]["cot"] / bezier[g]["cot"]) for g in at_2]
    if not costs:
        return text
    text += " The parametrization-free optimum (direct collocation with free torques) costs " + (
        " and ".join(f"{cot:.4f} {g}" for g, cot, _ in costs)
        + " at 2 m/s ("
        + " and ".join(f"{gain:.0%}" for _, _, gain in costs)
        + f" below degree {top})"
    )
    if limit.get("transition"):
        text += f" and crosses at **{limit['transition']['speed']:.2f} m/s**"
    elif limit.get("transition_reason"):
        text += f"; its crossing: {limit['transition_reason']}"
    return text + "."


def convergence_block() -> str:
    """The convergence study's tables (docs/convergence.json), one heading level down."""
    from planar_biped.study.convergence_report import convergence_markdown

    text = convergence_markdown(_json("convergence.json"), CONVERGENCE_COMMAND)
    return re.sub(r"^(#+) ", r"#\1 ", text, flags=re.MULTILINE).rstrip("\n") + "\n"


def cli_block() -> str:
    """Every subcommand's usage and one-line help, from the parser itself."""
    import argparse

    from planar_biped.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    out = ["```"]
    for name, command in sub.choices.items():
        usage = " ".join(command.format_usage().split()).removeprefix("usage: ")
        out += [f"# {helps[name]}", usage]
    return "\n".join([*out, "```"]) + "\n"


SUBPACKAGES = [
    "model",
    "hzd",
    "nlp",
    "gaits",
    "collocation",
    "sim",
    "viz",
    "study",
    "validate",
    "cli",
]


def _summary(path: Path) -> str:
    """The first sentence of a module's docstring, for a table cell (Sphinx roles dropped)."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    text = " ".join(doc.split("\n\n")[0].split())
    end = re.search(r"\.\s+(?=[A-Z])", text)
    text = text if end is None else text[: end.start() + 1]
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text).replace("``", "`")
    return text.replace("|", "\\|")


def modules_block() -> str:
    """One table per layer of the package: every module and what it holds (its docstring),
    so docs/architecture.md lists exactly the files there are."""
    package = ROOT / "planar_biped"
    groups = {"top level": sorted(p for p in package.glob("*.py") if p.name != "__init__.py")}
    for name in SUBPACKAGES:
        groups[f"{name}/"] = sorted(
            p for p in (package / name).glob("*.py") if p.name not in ("__init__.py", "__main__.py")
        )
    unlisted = {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    if unlisted - set(SUBPACKAGES):
        raise KeyError(
            f"subpackages missing from SUBPACKAGES: {sorted(unlisted - set(SUBPACKAGES))}"
        )
    tables = []
    for title, paths in groups.items():
        rows = [f"| `{p.relative_to(package).as_posix()}` | {_summary(p)} |" for p in paths]
        tables.append("\n".join([f"| {title} | what it holds |", "| --- | --- |", *rows]))
    return "\n\n".join(tables) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "table1": table1_block,
    "headline": headline_block,
    "modules": modules_block,
    "cli": cli_block,
    "convergence": convergence_block,
}
_BLOCK = re.compile(
    r"(<!-- begin generated: (?P<name>[\w-]+) -->\n)(?P<body>.*?)"
    r"(<!-- end generated: (?P=name) -->)",
    re.DOTALL,
)


def pages() -> list[Path]:
    """README.md and every Markdown page of docs/."""
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


def rendered(text: str) -> str:
    """``text`` with every generated block rendered anew (KeyError for an unknown name)."""
    return _BLOCK.sub(lambda m: m.group(1) + BLOCKS[m.group("name")]() + m.group(4), text)


def stale() -> list[str]:
    """``page: block`` for every block whose text differs from what its JSON gives."""
    out = []
    for page in pages():
        text = page.read_text(encoding="utf-8")
        for m in _BLOCK.finditer(text):
            if m.group("body") != BLOCKS[m.group("name")]():
                out.append(f"{page.relative_to(ROOT)}: {m.group('name')}")
    return out


def rewrite_blocks() -> None:
    for page in pages():
        text = page.read_text(encoding="utf-8")
        new = rendered(text)
        if new != text:
            page.write_text(new, encoding="utf-8")
            print(f"rewrote {page.relative_to(ROOT)}")


def run_study(study: Study) -> None:
    """Run one study into a temporary folder and copy what docs/ shows."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / study.name
        command = [part.replace("{out}", str(out)) for part in study.command]
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True, cwd=ROOT)
        for source, target in study.copies.items():
            shutil.copyfile(out / source, DOCS / target)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", action="store_true", help="only rewrite the blocks")
    parser.add_argument("--check", action="store_true", help="exit 1 when a block is stale")
    parser.add_argument(
        "--only", help="comma-separated studies: " + ",".join(s.name for s in STUDIES)
    )
    args = parser.parse_args(argv)
    if args.check:
        bad = stale()
        for line in bad:
            print(f"stale: {line} (run python docs/regenerate.py --blocks)")
        return 1 if bad else 0
    if not args.blocks:
        wanted = set(args.only.split(",")) if args.only else {s.name for s in STUDIES}
        for study in STUDIES:
            if study.name in wanted:
                run_study(study)
    rewrite_blocks()
    return 0


if __name__ == "__main__":
    sys.exit(main())
