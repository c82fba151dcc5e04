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
import itertools
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent


@dataclass(frozen=True)
class Study:
    """One command of the package and the files of its output folder that docs/ shows
    (``{out}``: a fresh temporary folder; ``copies``: output path, relative to it and possibly
    in a subfolder, -> name in docs/; ``optional``: the sources a finished run may lack, e.g.
    a stage that solved no point: their copy in docs/ is removed, so that no page shows the
    last run's file beside this run's JSON, and their blocks say "not computed yet")."""

    name: str
    command: list[str]
    copies: dict[str, str] = field(default_factory=dict)
    optional: frozenset[str] = frozenset()


def _same(*names: str) -> dict[str, str]:
    return {n: n for n in names}


CONVERGENCE_COMMAND = (
    "planar-biped convergence --out convergence --speeds 1.0:2.4:0.1 "
    "--collocation-speeds 1.4:2.0:0.2 --collocation-starts 3 --jobs 2"
)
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
        {
            **_same("convergence.json", "convergence_transition.png", "convergence_curves.png"),
            "claims.md": "claims_table.md",  # shown by docs/claims.md's claims_table block
            # the collocation sweep of its last stage (DIR/collocation/, a sweep folder)
            "collocation/sweep.json": "collocation_sweep.json",
            "collocation/table1.md": "collocation_table1.md",
            "collocation/fig3a_cot_vs_speed.png": "collocation_fig3a.png",
        },
        optional=frozenset(
            {
                "collocation/sweep.json",
                "collocation/table1.md",
                "collocation/fig3a_cot_vs_speed.png",
            }
        ),
    ),  # about an hour on two cores
    Study(
        "maneuver",
        [sys.executable, str(DOCS / "maneuver_figure.py"), "{out}"],
        _same("transition_maneuver.png", "replay_walking.png", "maneuvers.json"),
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
    from planar_biped.paper import PAPER_TRANSITION_SPEED

    sweep = _json("sweep.json")
    settings, transition = sweep["settings"], sweep["transition"]
    walk, run = (_row(sweep, g)["metrics"]["cot"] for g in ("walking", "running"))
    lines = [
        f"At the paper's parametrization (stance Bézier degree {settings['degree']}, flight "
        f"degree {settings.get('flight_degree', 3)}) **running becomes cheaper than walking at "
        f"{transition['speed']:.2f} m/s** (`planar-biped sweep`; at 2 m/s walking costs "
        f"{walk:.4f}, running {run:.4f}); the paper finds {PAPER_TRANSITION_SPEED:.2f} m/s, "
        "humans about 2 m/s."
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
    limit = doc.get("collocation") or {}
    lead = ("Richer Bézier parametrizations move it" if limit.get("transition")
            else "The crossing belongs to that parametrization, not to the robot")  # fmt: skip
    text = (
        f"{lead}: at stance degrees "
        f"{top - 3}-{top} it lies at **{min(rich):.2f}-{max(rich):.2f} m/s**"
    )
    if rate and rate["transition"]:
        text += (
            f" ({rate['transition']['speed']:.2f} m/s at degree {top} with a "
            f"{rate['max_torque_rate']:.0e}".replace("e+0", "e")
            + " N m/s torque-rate bound)"
        )
    text += f", and it has not converged by degree {top} (`planar-biped convergence`)."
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
        t = limit["transition"]
        paper = (by_degree.get(6) or {}).get("transition")  # the paper's stance degree
        text += (
            f"; it crosses at **{t['speed']:.2f} m/s** (direct collocation, between"
            f" {t['between'][0]:g} and {t['between'][1]:g} m/s, ±{_mesh_speed_error(limit):.2f}"
            f" m/s from its mesh rule; {_mesh_verdict(_Convergence(doc))}; "
            f"{_starts_clause(limit)})"
        )
        if paper:
            gap = t["speed"] - paper["speed"]
            text += (
                f", {abs(gap):.2f} m/s {'above' if gap > 0 else 'below'} the paper's "
                f"parametrization's and {_beside(t['speed'], rich)} degrees {top - 3}-{top}'"
            )
    elif limit.get("transition_reason"):
        text += f"; its crossing: {limit['transition_reason']}"
    return text + "."


def _beside(speed: float, speeds: list[float]) -> str:
    """Where a speed lies against a range of them: "above", "below" or "within"."""
    return "above" if speed > max(speeds) else "below" if speed < min(speeds) else "within"


def starts_spread(limit: dict) -> float | None:
    """The largest relative spread (max - min) / min of the converged starts' cots at one
    point of the collocation sweep (None: no point has two converged starts)."""
    spreads = [
        (max(cots) - min(cots)) / min(cots)
        for rows in (limit.get("local_optima") or {}).values()
        for _, cots in rows
        if len(cots) > 1
    ]
    return max(spreads) if spreads else None


def _starts_clause(limit: dict) -> str:
    """How the collocation points were started and how far apart their local optima lie."""
    from planar_biped.collocation.optimize import START_DEGREE_STEP
    from planar_biped.defaults import DEFAULT_DEGREE

    n = limit.get("starts", 1)
    if n < 2:
        return (
            f"each point from one start, the Bézier optimum of stance degree {DEFAULT_DEGREE}; "
            "the collocation NLP has other local optima (`--collocation-starts`)"
        )
    degrees = ", ".join(str(DEFAULT_DEGREE + START_DEGREE_STEP * k) for k in range(n))
    spread = starts_spread(limit)
    text = f"each point the cheapest of {n} starts, the Bézier optima of stance degrees {degrees}"
    if spread is not None:
        text += f", whose local optima lie up to {_pct(spread, '.1f')} apart"
    return text


def _mesh_speed_error(limit: dict) -> float:
    """How far [m/s] the collocation crossing may move if each cot at its bracket erred by the
    mesh rule's worst change (N against 2 N): that error in the cot difference over the
    difference's slope between the bracket's speeds."""
    t = limit["transition"]
    v0, v1 = t["between"]
    curves = {g: dict(map(tuple, pts)) for g, pts in limit["curves"].items()}
    diff = [curves["walking"][v] - curves["running"][v] for v in (v0, v1)]
    slope = abs(diff[1] - diff[0]) / (v1 - v0)
    worst = max(c for pts in limit["mesh_changes"].values() for _, c in pts if c is not None)
    return 2 * worst * t["cot"] / slope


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


# ---- docs/results.md: the prose around Table 1, every number and verdict from the JSON ---
NODES_TOLERANCE = 0.005  # the quadrature is converged when 20-40 nodes agree this well in cot


_UNIT = re.compile(r"(m|cm|ms|s|Hz|N|m/s|%)\W*$")


def _wrap(text: str) -> str:
    """One paragraph as the pages wrap their prose (95 columns), never breaking a number from
    its unit nor starting a line with what Markdown reads as a quote or a list ("> 0.0264")."""
    words = text.split(" ")
    glued = [words[0]]
    for word in words[1:]:
        unit = _UNIT.match(word) and re.search(r"\d$", glued[-1])
        if unit or word[:1] in "<>+-*#|" or word == "vs":
            glued[-1] += "\0" + word
        else:
            glued.append(word)
    wrapped = textwrap.fill(" ".join(glued), 95, break_long_words=False, break_on_hyphens=False)
    return wrapped.replace("\0", " ") + "\n"


def _fraction(ratio: float) -> str:
    """``ratio`` as the fraction a sentence says ("half", "a third of"), else a per cent."""
    for value, word in ((1 / 4, "a quarter of"), (1 / 3, "a third of"), (1 / 2, "half")):
        if abs(ratio / value - 1) < 0.12:
            return word
    return f"{ratio:.0%} of".replace("%", " %")


def _range(values: list[float], fmt: str, unit: str = "") -> str:
    """``lo-hi unit`` of the values as ``fmt`` shows them, one value when they agree."""
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return (lo if lo == hi else f"{lo}-{hi}") + unit


def _speeds_text(speeds: list[float]) -> str:
    """1.5, 1.6, 1.7 -> "1.5-1.7"; 2.4, 2.5 -> "2.4 and 2.5" (runs of the 0.1 m/s grid)."""
    runs: list[list[float]] = []
    for v in sorted(speeds):
        if runs and abs(v - runs[-1][-1] - 0.1) < 1e-6:
            runs[-1].append(v)
        else:
            runs.append([v])
    parts = [
        f"{r[0]:.1f}-{r[-1]:.1f}" if len(r) > 2 else " and ".join(f"{v:.1f}" for v in r)
        for r in runs
    ]
    return ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]


def _dearer_points(sweep: dict) -> tuple[int, int, list[list[tuple[str, float, float]]]]:
    """(points, points whose starts agree within BEST_WITHIN, the others grouped by size):
    an other is (gait, speed, how much dearer the worse start settled), and a group starts
    where the excess jumps by more than 3x."""
    from planar_biped.gaits.optimize import BEST_WITHIN

    points = [(g, p) for g in ("walking", "running") for p in sweep["gaits"][g]]
    off = sorted(
        (
            (g, p["speed"], p["starts"]["cot_spread"] / p["metrics"]["cot"])
            for g, p in points
            if p["starts"]["cot_spread"] > BEST_WITHIN * p["metrics"]["cot"]
        ),
        key=lambda x: x[2],
    )
    groups: list[list[tuple[str, float, float]]] = []
    for item in off:
        if groups and item[2] <= 3 * groups[-1][-1][2]:
            groups[-1].append(item)
        else:
            groups.append([item])
    return len(points), len(points) - len(off), groups


def _group_text(group: list[tuple[str, float, float]]) -> str:
    where = ", ".join(
        f"{g} at {_speeds_text([s for gg, s, _ in group if gg == g])} m/s"
        for g in ("walking", "running")
        if any(gg == g for gg, _, _ in group)
    )
    return f"{_range([100 * x for _, _, x in group], '.2g')} % ({where})"


def _variants(fidelity: dict, group: str) -> list[dict]:
    """The fidelity study's variants of one group that found a transition."""
    return [v for v in fidelity["variants"] if v["group"] == group and v["transition"]]


def _crossing(variant: dict) -> float:
    return variant["transition"]["speed"]


def continuation_block() -> str:
    """The default sweep's starts (docs/sweep.json) and the fidelity study's range of the
    transition over the paper's unknowns (docs/fidelity.json)."""
    from planar_biped.gaits.optimize import BEST_WITHIN

    sweep, fidelity = _json("sweep.json"), _json("fidelity.json")
    n, agree, groups = _dearer_points(sweep)
    converged = sum(p["converged"] for g in sweep["gaits"].values() for p in g)
    text = (
        "`planar-biped sweep` with the defaults gives the figure above (also Fig. 4a/4b, the "
        "parts of the cost, and Fig. 3b/3c, the touchdown configurations with the impact "
        "force, below): "
        + (f"all {n} gaits converge" if converged == n else f"{converged} of {n} gaits converge")
        + f", every speed reached by continuation from both sides (at {agree} of the {n} points "
        f"both sides reach the same optimum within {BEST_WITHIN:.1%}".replace("%", " %")
    )
    if groups:
        text += (
            "; at the others one side settles "
            + " or ".join(_group_text(g) for g in groups)
            + " dearer"
        )
    base = _variants(fidelity, "baseline")[0]
    paper = [v for v in fidelity["variants"] if v["group"] != "degree" and v["transition"]]
    clearance = [base, *_variants(fidelity, "clearance")]
    mu = [base, *_variants(fidelity, "mu")]
    flight = max(_variants(fidelity, "min_flight"), key=lambda v: v["settings"]["min_flight"])
    nodes = [base, *_variants(fidelity, "nodes")]
    spread = max(
        max(c) / min(c) - 1
        for c in ([v["table1"][g]["cot"] for v in nodes] for g in ("walking", "running"))
    )
    node_counts = sorted(v["settings"]["nodes"] for v in nodes)
    counts = ", ".join(str(k) for k in node_counts[:-1]) + f" and {node_counts[-1]}"
    agreement = (
        f"agree within {NODES_TOLERANCE:.1%} in cot"
        if spread <= NODES_TOLERANCE
        else f"differ by up to {spread:.1%} in cot"
    ).replace("%", " %")
    shift = max(abs(_crossing(v) - _crossing(base)) for v in paper)
    degree_shift = max(abs(_crossing(v) - _crossing(base)) for v in _variants(fidelity, "degree"))
    text += (
        "). The [fidelity study](fidelity.md) (`planar-biped fidelity`) varies each of the "
        "paper's unknowns: with the paper's Bézier degrees every plausible choice gives "
        f"{_range([_crossing(v) for v in paper], '.2f')} m/s (swing clearance "
        f"{_range([100 * v['settings']['clearance'] for v in clearance], '.0f')} cm "
        f"{_range([_crossing(v) for v in clearance], '.2f')}, "
        + ", ".join(
            f"{re.sub(r' [0-9]{4}$', '', v['label'])}'s segment table {_crossing(v):.2f}"
            for v in _variants(fidelity, "segments")
        )
        + f", μ {_range([v['mu'] for v in mu], '.1f')} {_range([_crossing(v) for v in mu], '.2f')}"
        f", a {1000 * flight['settings']['min_flight']:.0f} ms shortest flight "
        f"{_crossing(flight):.2f}; {counts} quadrature nodes {agreement}). The Bézier degree "
        + ("itself moves it more" if degree_shift > shift else "moves it less")
        + ": see [convergence](convergence.md)."
    )
    return _wrap(text)


# (metric, subject, sign of subject - other in the paper, held: the noun phrase after "has",
#  not held: the clause, number format, unit); the steps' two are joined ("longer and
#  lower-frequency steps") when both hold.
RELATIONS = [
    ("w_stat", "walking", 1, "more static work", "does **not** have more static work", ".4f", ""),
    ("u_max_hip", "walking", 1, "larger torques", "does **not** have larger torques", ".0f",
     " N m"),
    ("w_imp", "walking", -1, "a smaller impact loss", "does **not** lose less at the impact",
     ".4f", ""),
    ("step_length", "walking", 1, "longer", "does **not** take longer steps", ".2f", " m"),
    ("step_frequency", "walking", -1, "lower-frequency", "does **not** take lower-frequency steps",
     ".1f", " Hz"),
    ("delta", "running", 1, "the larger δ", "does **not** have the larger δ", ".3f", ""),
]  # fmt: skip
# why a relation fails here, said when it does
WHY_NOT = {"w_imp": "this point-foot runner touches down almost tangentially from a short flight"}


def _relations(ours: dict, paper: dict) -> str:
    """The paper's walk/run relations at 2 m/s, each measured here: held or not held."""
    held: dict[str, list[str]] = {"walking": [], "running": []}
    failed = []
    for key, subject, sign, phrase, negated, fmt, unit in RELATIONS:
        other = "running" if subject == "walking" else "walking"
        if (paper[subject][key] - paper[other][key]) * sign <= 0:
            raise ValueError(f"the paper's {key} relation is not {subject} {phrase}")
        a, b = format(ours[subject][key], fmt), format(ours[other][key], fmt)
        if (ours[subject][key] - ours[other][key]) * sign > 0:
            held[subject].append(f"{phrase} ({a} {'>' if sign > 0 else '<'} {b}{unit}, held)")
        else:
            why = f": {WHY_NOT[key]}" if key in WHY_NOT else ""
            failed.append(f"{subject} {negated} ({a} vs {b}{unit}, not held{why})")
    steps = [h for h in held["walking"] if h.startswith(("longer ", "lower-frequency "))]
    walking = [h for h in held["walking"] if h not in steps]
    if steps:
        walking.append(" and ".join(steps) + " steps")
    clauses = []
    if walking:
        clauses.append("walking has " + ", ".join(walking))
    if held["running"]:
        clauses.append(("running " if walking else "running has ") + ", ".join(held["running"]))
    said = ", and ".join(clauses)
    return "; ".join(([said] if said else []) + failed)


def _step(metrics: dict) -> str:
    return f"{metrics['step_length']:.2f} m at {metrics['step_frequency']:.1f} Hz"


def _differences(ours: dict, paper: dict, flight: float) -> str:
    """Where this model's 2 m/s gaits differ from the paper's, and why where that is known."""
    walk, run, p_walk, p_run = ours["walking"], ours["running"], paper["walking"], paper["running"]
    parts = [f"the walking w_stat is {_fraction(walk['w_stat'] / p_walk['w_stat'])} the paper's"]
    if walk["w_stat"] < p_walk["w_stat"]:
        parts[-1] += (
            " because the fitted c_P is the one that makes the whole walking cot match, and this "
            f"model needs more positive work for it (its walk is {_step(walk)}, the paper's "
            f"{_step(p_walk)})"
        )
    lower = walk["u_max_hip"] < p_walk["u_max_hip"]
    parts.append(
        f"the walking hip-torque peak is {'lower' if lower else 'higher'} "
        f"({walk['u_max_hip']:.0f} vs {p_walk['u_max_hip']:.0f} N m)"
        + (" with it" if lower else "")
    )
    cheaper = run["cot"] < p_run["cot"]
    parts.append(
        f"running at 2 m/s is {abs(1 - run['cot'] / p_run['cot']):.0%}".replace("%", " %")
        + f" {'cheaper' if cheaper else 'dearer'} than the paper's ({run['cot']:.3f} vs "
        f"{p_run['cot']:.3f}), which moves the crossing to a {'lower' if cheaper else 'higher'}"
        " speed"
    )
    parts.append(
        f"the running impact loss is {_fraction(run['w_imp'] / p_run['w_imp'])} the paper's"
    )
    if run["w_imp"] < p_run["w_imp"]:
        parts[-1] += (
            f" because the optimal flight is short (about {flight:.2f} s) and the foot lands "
            "nearly tangentially"
        )
    higher = {g: ours[g]["delta"] > paper[g]["delta"] for g in ours}
    text = (
        f"the walking δ is {'higher' if higher['walking'] else 'lower'} ({walk['delta']:.3f} vs "
        f"{p_walk['delta']:.3f})"
    )
    if higher["walking"] == (walk["w_imp"] < p_walk["w_imp"]):  # the momentum an impact keeps
        text += (
            f", as its {'smaller' if higher['walking'] else 'larger'} impact loss "
            f"({walk['w_imp']:.4f} vs {p_walk['w_imp']:.4f}) implies"
        )
    text += (
        f", {'while' if higher['running'] != higher['walking'] else 'and'} the running δ is "
        f"{'higher' if higher['running'] else 'lower'} ({run['delta']:.3f} vs "
        f"{p_run['delta']:.3f}), its L⁻ being taken at lift-off before a flight that the "
        "paper's runner spends differently"
    )
    parts.append(text)
    kinds = {
        g: ("longer" if ours[g]["step_length"] > paper[g]["step_length"] else "shorter")
        + ", "
        + ("lower" if ours[g]["step_frequency"] < paper[g]["step_frequency"] else "higher")
        + "-frequency"
        for g in ours
    }
    steps = (
        f"both gaits take {kinds['walking']} steps than the paper's"
        if kinds["walking"] == kinds["running"]
        else f"walking takes {kinds['walking']} steps than the paper's, running "
        f"{kinds['running']} ones"
    )
    parts.append(
        f"{steps} (walking {_step(walk)} vs {_step(p_walk)}, running {_step(run)} vs "
        f"{_step(p_run)}): the step the optimizer chooses when electric energy is the only cost, "
        "for a model whose segments and constraints the paper does not fully give (`fidelity.md`)"
    )
    return "; ".join(parts)


def relations_block() -> str:
    """The paper's walk/run relations and where the numbers differ from the paper's, at 2 m/s
    (docs/sweep.json beside planar_biped.paper.PAPER_TABLE1)."""
    from planar_biped.paper import PAPER_TABLE1

    sweep = _json("sweep.json")
    ours = {g: _row(sweep, g)["metrics"] for g in ("walking", "running")}
    flight = ours["running"]["flight_duration"]
    return _wrap(
        f"The paper's walk/run relations at 2 m/s, as measured here: "
        f"{_relations(ours, PAPER_TABLE1)}. Where the numbers differ: "
        f"{_differences(ours, PAPER_TABLE1, flight)}."
    )


def calibration_block() -> str:
    """The calibrated c_P (docs/sweep.json, the default it ran with) and the transition over a
    decade of c_P (docs/transition_vs_cp.json, on the grid of the command's defaults)."""
    from planar_biped.paper import PAPER_TABLE1

    sweep, rows = _json("sweep.json"), _json("transition_vs_cp.json")
    c_p = sweep["c_P"]
    walk = _row(sweep, "walking")["metrics"]["cot"]
    factors = [r["c_P"] / c_p for r in rows]
    crossings = [r["transition"]["speed"] for r in rows if r["transition"]]
    span = max(factors) / min(factors)
    decade = "a decade" if abs(span / 10 - 1) < 0.05 else f"a factor {span:.0f}"
    start, stop, step = _default("transition-vs-cp", "speeds").split(":")
    return _wrap(
        "c_P [W/(N m)²] = R / (k_t n)² is the copper-loss coefficient of the motors, which the "
        "paper does not state. Protocol: fit one number, predict the rest. `planar-biped "
        "calibrate` finds the c_P at which the optimal walking gait at 2 m/s costs the paper's "
        f"{PAPER_TABLE1['walking']['cot']:.4f}: **c_P = {c_p:.3e}**".replace("e-0", "e-")
        + f" (bisection in log c_P; at this value the sweep's walk at 2 m/s costs {walk:.5f}). "
        'That value, "calibrated to Table 1, walking cot at 2 m/s", is the default of '
        "`optimize`, `sweep` and `fidelity` (`--cp` overrides it); `calibrate` fits it, "
        "`transition-vs-cp` scales it (`--factors`), and `simulate`, `replay` and `transition` "
        "use the c_P recorded in the gait files. The running cost, the transition speed and "
        "every other Table 1 entry are predictions. `planar-biped calibrate --quantity w_stat` "
        "fits the static work instead (a study option); `planar-biped transition-vs-cp` shows "
        f"the transition speed over {decade} of c_P: "
        + (
            f"from {min(factors):.2g} to {max(factors):.2g} times the calibrated value it "
            f"stays at {_range(crossings, '.2f')} m/s"
            if len(crossings) == len(rows)
            else f"it crosses at {len(crossings)} of the {len(rows)} values of c_P"
        )
        + f" (`transition_vs_cp.png`, speeds {start}-{stop} m/s in steps of {step})."
    )


def _default(command: str, option: str) -> str:
    """The default of one option of one subcommand, from the parser itself."""
    from planar_biped.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command].get_default(option)


def table1_intro_block() -> str:
    """The README's words before Table 1: the one fitted number, c_P (docs/sweep.json)."""
    c_p = f"{_json('sweep.json')['c_P']:.3e}".replace("e-0", "e-")
    return _wrap(
        "**Table 1** at 2 m/s, beside the paper's (`planar-biped sweep`, `results/table1.md`). "
        f"The walking cot is the one number fitted (the motor coefficient c_P = {c_p} W/(N m)², "
        "`planar-biped calibrate`); every other entry is a prediction:"
    )


def clearance_block() -> str:
    """The swing-foot clearance the sweep ran with (docs/sweep.json) and the lift-off bound."""
    from planar_biped.defaults import MIN_LIFTOFF_SPEED

    clearance = _json("sweep.json")["settings"]["clearance"]
    return _wrap(
        f"The swing foot must clear the ground by {100 * clearance:.0f} cm at mid-step through "
        "a bound h·16 s²(1 − s)² with zero slope at lift-off and touchdown, and the released foot "
        f"lifts off at ≥ {MIN_LIFTOFF_SPEED:g} m/s: a bound with a slope at the ends "
        "(h·4 s(1 − s)) forces the released foot up and the swing foot down at touchdown, a "
        "collision that costs several times the paper's impact loss ([physics](physics.md))."
    )


def _steps(n: int) -> str:
    return {1: "one step", 2: "two steps"}.get(n, f"{n} steps")


def _in_steps(maneuver: dict) -> str:
    return "in " + _steps(maneuver["steps"])


def maneuvers_block() -> str:
    """The transition maneuvers' costs and the simulated steps after the walk -> run one
    (docs/maneuvers.json, written by docs/maneuver_figure.py)."""
    doc = _json("maneuvers.json")
    cot = {(g["gait"], g["speed"]): g["cot"] for g in doc["gaits"]}
    w2r, r2w, r2w2 = doc["walk_to_run"], doc["run_to_walk"], doc["run_to_walk_two_steps"]
    up, down = doc["walk_to_run_slow_fast"], doc["run_to_walk_fast_slow"]
    slow, fast, speed = up["from_speed"], up["to_speed"], w2r["from_speed"]
    at_speed = f"walking {cot['walking', speed]:.3f}, running {cot['running', speed]:.3f}"
    both = f"walking {cot['walking', slow]:.3f}, running {cot['running', fast]:.3f}"
    sim = doc["simulation"]
    worst = max(sim["worst_duration_error"], sim["worst_speed_error"])
    fits = _pct(worst, ".3f") if worst >= 5e-6 else "better than 0.001 %"
    reproduced = (
        f"reproduce the target {sim['target_gait']} orbit's step duration and speed to {fits} "
        f"(all {sim['steps_after']} {sim['target_gait']} steps, from a start off the orbit by "
        f"{sim['perturb']:g} in the reduced state, `simulate`'s default `--perturb`)"
        if sim["matches_target"] and not sim["failure"]
        else f"do not reproduce the target orbit ({sim['failure'] or 'more than 0.5 % off'})"
    )
    return _wrap(
        f"At {speed:g} m/s walk→run {_in_steps(w2r)} costs cot {w2r['cot']:.3f} ({at_speed}) "
        f"and run→walk {_in_steps(r2w)} {r2w['cot']:.3f} ({r2w2['cot']:.3f} when spread over "
        f"{_steps(r2w2['steps'])}); walking {slow:g} m/s → running {fast:g} m/s "
        + (
            f"works too, {_in_steps(up)} at cot {up['cot']:.3f} ({both}), and back "
            f"{_in_steps(down)} at {down['cot']:.3f}"
            if all(m["converged"] for m in (w2r, r2w, r2w2, up, down))
            else "and back: not every maneuver converged"
        )
        + f". After the transition the simulated steps {reproduced}."
    )


# ---- docs/convergence.md: the questions, what the package stands behind, the collocation ---
# limit; every number and every verdict from docs/convergence.json
TRANSITION_AGREE = 0.05  # [m/s] the transition has converged when the top three degrees agree
COT_STEP = 0.005  # the cot has converged when one more degree moves it less than this
PARALLEL_WITHIN = 0.02  # the cost curves "stay within 2 % of each other" near the crossing
SHARP_SHIFT = 0.1  # [m/s] a crossing that a sub-per-cent change of the cots moves this far
DASH = "–"


def _pct(x: float, fmt: str = ".1f") -> str:
    return f"{100 * x:{fmt}} %"


def _sci(x: float, digits: int = 1) -> str:
    """252228 as "2.5e5" (the page's short scientific form)."""
    mantissa, exponent = f"{x:.{digits}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _span(values: list[float], fmt: str, unit: str = "") -> str:
    """``lo–hi unit`` as ``fmt`` shows them (the page's en dash), one value when they agree."""
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return (lo if lo == hi else f"{lo}{DASH}{hi}") + unit


def _below(x: float) -> str:
    """The smallest tenth of a per cent above ``x``: 0.0026 -> "0.3 %" ("less than 0.3 %")."""
    return f"{math.floor(1000 * x + 1) / 10:.1f} %"


def _gap(at_2: dict) -> float:
    """How much cheaper running is than walking, 1 - running / walking cot."""
    return 1 - at_2["running"]["cot"] / at_2["walking"]["cot"]


def _t(setting: dict | None) -> float | None:
    return setting["transition"]["speed"] if setting and setting["transition"] else None


def _ts(setting: dict | None, fmt: str = ".3f") -> str:
    speed = _t(setting)
    return "none" if speed is None else format(speed, fmt)


@dataclass
class _Convergence:
    """docs/convergence.json read for the page: the settings by kind, the collocation."""

    doc: dict

    def __post_init__(self) -> None:
        from planar_biped.defaults import DEFAULT_DEGREE, FLIGHT_DEGREE

        rows = self.doc["settings"]
        self.paper, self.flight3 = DEFAULT_DEGREE, FLIGHT_DEGREE
        plain = [r for r in rows if r["family"] in ("stance degree", "flight degree")]
        self.stance = {r["degree"]: r for r in plain if r["flight_degree"] == FLIGHT_DEGREE}
        self.flight = {r["flight_degree"]: r for r in plain if r["degree"] == DEFAULT_DEGREE}
        self.top = max(self.stance)
        self.rich = [d for d in sorted(self.stance) if d >= self.top - 3]
        self.limit = self.doc.get("collocation") or {"at_2": {}, "reasons": {}}
        self.variants = self.doc.get("collocation_variants") or {}
        speeds = self.doc["speeds"]
        self.step = min(b - a for a, b in itertools.pairwise(speeds))

    def family(self, family: str, degree: int) -> dict | None:
        return next(
            (r for r in self.doc["settings"] if r["family"] == family and r["degree"] == degree),
            None,
        )

    def transition_converged(self) -> bool:
        last = [_t(self.stance[d]) for d in sorted(self.stance)[-3:]]
        return None not in last and max(last) - min(last) <= TRANSITION_AGREE  # type: ignore

    def cot_steps(self) -> dict[str, float]:
        """Each gait's 2 m/s cot change from the second-highest stance degree to the top."""
        top, below = self.stance[self.top]["at_2"], self.stance[self.top - 1]["at_2"]
        return {g: 1 - top[g]["cot"] / below[g]["cot"] for g in ("walking", "running")}

    def cot_converged(self) -> bool:
        return max(abs(x) for x in self.cot_steps().values()) <= COT_STEP

    def band(self, setting: dict) -> list[float]:
        """The grid speeds around the crossing at which the cots stay within PARALLEL_WITHIN
        of each other (the run of such speeds that holds the crossing's bracket)."""
        walk, run = (dict(map(tuple, setting["curves"][g])) for g in ("walking", "running"))
        both = sorted(set(walk) & set(run))
        near = [abs(walk[v] - run[v]) / walk[v] <= PARALLEL_WITHIN for v in both]
        lo, hi = setting["transition"]["between"]
        runs: list[list[float]] = []
        for v, ok in zip(both, near, strict=True):
            if ok and runs and runs[-1][-1] == both[both.index(v) - 1]:
                runs[-1].append(v)
            elif ok:
                runs.append([v])
        held = [r for r in runs if any(abs(v - lo) < 1e-9 or abs(v - hi) < 1e-9 for v in r)]
        return held[0] if held else []

    def rate_change(self, degree: int) -> float:
        """The largest change of a 2 m/s cot the torque rate bound makes at ``degree``."""
        plain, rate = self.stance[degree]["at_2"], self.family("torque rate", degree)["at_2"]
        return max(abs(rate[g]["cot"] / plain[g]["cot"] - 1) for g in rate)

    def limit_mesh(self) -> tuple[float | None, int, int]:
        """(the worst mesh change, points meeting the mesh rule, points) of the collocation
        sweep's converged points (None when no change is recorded)."""
        from planar_biped.collocation.optimize import MESH_TOLERANCE

        changes = [c for pts in (self.limit.get("mesh_changes") or {}).values() for _, c in pts]
        known = [c for c in changes if c is not None]
        met = sum(c <= MESH_TOLERANCE for c in known)
        return (max(known) if known else None), met, len(changes)

    def limit_grid(self) -> list[float]:
        return sorted({v for pts in (self.limit.get("curves") or {}).values() for v, _ in pts})


def _mesh_verdict(c: _Convergence) -> str:
    """The collocation sweep's mesh rule over its points, for a sentence."""
    from planar_biped.collocation.optimize import MESH_TOLERANCE

    worst, met, n = c.limit_mesh()
    rule = _pct(MESH_TOLERANCE, "g")
    if worst is None:
        return "the mesh rule's change is not recorded" + (f" at its {n} points" if n else "")
    every = "every point" if met == n else f"{met} of the {n} points"
    return (
        f"the mesh rule's worst change over the {n} points is {_pct(worst, '.2f')}, {every} "
        f"within {rule}"
    )


def _limit_transition_text(c: _Convergence) -> str:
    t = c.limit["transition"]
    lo, hi = t["between"]
    grid = c.limit_grid()
    return (
        f"**{t['speed']:.3f} m/s** by direct collocation (between {lo:g} and {hi:g} m/s of its "
        f"{grid[0]:.1f}{DASH}{grid[-1]:.1f} m/s grid); {_mesh_verdict(c)}; "
        f"{_starts_clause(c.limit)}"
    )


def _rows(c: _Convergence) -> list[tuple[str, str, str]]:
    """(question, answer, command) of the page's table."""
    paper, top, f3 = c.paper, c.top, c.flight3
    six, high = c.stance[paper], c.stance[top]
    sweep = _json("sweep.json")
    grid = sweep["speeds"]
    rows = [
        (
            "What does the paper's model, at the paper's parametrization, predict?",
            f"**{_ts(six)} m/s** (stance {paper} / flight {f3}); walking cot "
            f"{six['at_2']['walking']['cot']:.4f}, running {six['at_2']['running']['cot']:.4f} at "
            "2 m/s",
            f"`planar-biped sweep` ({_ts(sweep)} m/s on its "
            f"{grid[0]:g}{DASH}{grid[-1]:g} m/s grid"
            + (" too" if _ts(sweep) == _ts(six) else "")
            + f') or the row "stance {paper} / flight {f3}"',
        )
    ]
    degrees = [d for d in sorted(c.stance) if d >= paper]
    speeds = {d: _t(c.stance[d]) for d in degrees}
    moves = "falls" if speeds[top] < speeds[paper] else "rises"
    verdict = (f"**Yes, by degree {top}.**" if c.transition_converged()
               else f"**No, not by degree {top}.**")  # fmt: skip
    listing = ", ".join(f"{speeds[d]:.3f} ({d})" for d in degrees[1:-1])
    rows.append(
        (
            "Does the transition converge as the stance degree grows?",
            f"{verdict} It {moves} from {speeds[paper]:.3f} ({paper}) to {listing} and "
            f"{speeds[top]:.3f} m/s ({top}); degrees {c.rich[0]}{DASH}{c.rich[-1]} give "
            f"{_span([_t(c.stance[d]) for d in c.rich], '.2f')} m/s",
            f'rows "stance {min(c.stance)} … {top} / flight {f3}"',
        )
    )
    if c.limit.get("transition"):
        rows.append(
            (
                "What is the parametrization-free transition?",
                _limit_transition_text(c),
                "`planar-biped convergence` (its collocation sweep, `convergence/collocation/`)",
            )
        )
    steps = c.cot_steps()
    lead = max(steps, key=lambda g: abs(steps[g]))
    other = "running" if lead == "walking" else "walking"
    done = c.cot_converged()
    ends = {g: (six["at_2"][g]["cot"], high["at_2"][g]["cot"]) for g in steps}
    rows.append(
        (
            "Does the cot converge?",
            ("Yes" if done else "Not yet")
            + f": the 2 m/s {lead} cot {'falls' if ends[lead][1] < ends[lead][0] else 'rises'} "
            f"{ends[lead][0]:.4f} → {ends[lead][1]:.4f} from degree {paper} to {top}, "
            f"{'only' if done else 'still'} {_pct(abs(steps[lead]))} from {top - 1} to {top}; "
            f"{other} {ends[other][0]:.4f} → {ends[other][1]:.4f}",
            "same rows",
        )
    )
    fmax = max(c.flight)
    run = {f: c.flight[f]["at_2"]["running"] for f in c.flight}
    step = abs(1 - run[fmax]["cot"] / run[fmax - 1]["cot"])
    shift = abs(_t(c.flight[fmax]) - _t(c.flight[f3]))
    little = step <= COT_STEP and shift < abs(speeds[top] - speeds[paper])
    rate = max(m["torque_rate_max"] for m in run.values())
    price = (f", at the price of flight torque rates up to {_sci(rate)} N m/s"
             if rate > run[f3]["torque_rate_max"] else "")  # fmt: skip
    rows.append(
        (
            "Does the flight degree matter?",
            f"{'Little' if little else 'Yes'}: flight {f3} → {fmax} moves the transition "
            f"{_ts(c.flight[f3])} → {_ts(c.flight[fmax])} m/s and the running cot "
            f"{run[f3]['cot']:.4f} → {run[fmax]['cot']:.4f} ({_pct(step)} from {fmax - 1} to "
            f"{fmax}){price}",
            f'rows "stance {paper} / flight {f3} … {fmax}"',
        )
    )
    rows.append(_braking_row(c))
    rows += _three_ways(c)
    return rows


def _braking_row(c: _Convergence) -> tuple[str, str, str]:
    from planar_biped.study.convergence import ACTUATOR_RATE

    six, high = c.stance[c.paper]["at_2"], c.stance[c.top]["at_2"]
    less = all(high[g]["w_brake"] < six[g]["w_brake"] for g in ("walking", "running"))
    text = (
        (
            "**No.** The larger degrees brake *less*"
            if less
            else "**Possibly.** The larger degrees do not all brake less"
        )
        + f": walking w_brake {six['walking']['w_brake']:.4f} ({c.paper}) → "
        f"{high['walking']['w_brake']:.4f} ({c.top}), hard braking "
        f"{_pct(six['walking']['hard_braking_share'])} → "
        f"{_pct(high['walking']['hard_braking_share'])} of the step; running "
        f"{six['running']['w_brake']:.4f} → {high['running']['w_brake']:.4f}."
    )
    free, bounded = c.limit["at_2"], (c.variants.get("torque rate") or {}).get("at_2", {})
    from planar_biped.collocation.optimize import MESH_TOLERANCE

    for gait in (g for g in ("walking", "running") if g in free and g in bounded):
        a, b = bounded[gait]["cot"], free[gait]["cot"]
        keeps = abs(a / b - 1) <= MESH_TOLERANCE
        starts = (c.limit.get("starts", 1), (c.variants.get("torque rate") or {}).get("starts", 1))
        text += (
            f" The {gait} collocation "
            + ("keeps its cot" if keeps else f"pays {_pct(a / b - 1, '.2f')} more")
            + f" ({a:.4f} against {b:.4f}) under a {_sci(ACTUATOR_RATE, 0)} N m/s torque rate "
            "bound"
            + ("" if starts[0] == starts[1] else
               f" (from {starts[1]} start against the free optimum's {starts[0]})")
        )  # fmt: skip
    return (
        f"Is the gain beyond degree {c.paper} bought with braking or torque spikes?",
        text,
        "columns w_brake, hard braking; the collocation section",
    )


def _three_ways(c: _Convergence) -> list[tuple[str, str, str]]:
    """The rows (a), (b), (c): the transition with the URDF's limits, with a torque rate
    bound, with braking charged, at the paper's degree and the top one."""
    paper, top = c.paper, c.top
    rate6, rate12 = c.family("torque rate", paper), c.family("torque rate", top)
    brake6, brake12 = c.family("braking cost", paper), c.family("braking cost", top)
    bound = rate6["max_torque_rate"]
    six = c.stance[paper]["at_2"]
    rates = [six[g]["torque_rate_max"] for g in ("walking", "running")]
    keep = "keep" if max(rates) <= bound else "exceed"
    k = brake12["braking_cost"]
    counts = "the cost counts \\|P\\|" if k == 1 else f"the cost adds {k:g} max(−P, 0)"
    bottom = _t(brake12) is not None and _t(brake12) - c.doc["speeds"][0] <= c.step + 1e-9
    charged = {g: m["cot"] + k * m["w_brake"] for g, m in brake12["at_2"].items()}
    gap = 1 - charged["running"] / charged["walking"]
    return [
        (
            "(a) The transition with the URDF's limits only",
            f"{_ts(c.stance[paper])} m/s at degree {paper}, {_ts(c.stance[top])} m/s at degree "
            f"{top}",
            '"The transition three ways"',
        ),
        (
            f"(b) With a real actuator's torque rate bound, {_sci(bound, 0)} N m/s",
            f"{_ts(rate6)} m/s at degree {paper} (its optima {keep} the bound: "
            f"{_sci(rates[0], 2)} and {_sci(rates[1], 2)} N m/s), **{_ts(rate12)} m/s** at "
            f"degree {top}, whose 2 m/s cots change by less than {_below(c.rate_change(top))}",
            "same",
        ),
        (
            f"(c) With braking charged as driving (k = {k:g}: {counts})",
            f"{_ts(brake6)} m/s at degree {paper}; **{_ts(brake12)} m/s** at degree {top}"
            + (", near the bottom of the grid" if bottom else "")
            + f": with braking charged, degree-{top} running is {_pct(abs(gap), '.0f')} "
            f"{'cheaper' if gap > 0 else 'dearer'} than walking at 2 m/s (charged cots "
            f"{charged['walking']:.4f} and {charged['running']:.4f})",
            "same",
        ),
    ]


def questions_block() -> str:
    """docs/convergence.md's table "Which number answers which question"."""
    c = _Convergence(_json("convergence.json"))
    lines = ["| question | answer (from the tables below) | command |", "| --- | --- | --- |"]
    lines += [f"| {q} | {a} | {cmd} |" for q, a, cmd in _rows(c)]
    return "\n".join(lines) + "\n"


def _limit_crossing_state(c: _Convergence) -> str:
    """What the collocation says of the crossing, for the end of a sentence."""
    reason = c.limit.get("transition_reason") or ""
    if reason.startswith("not finished") or not reason:
        return "has no crossing yet"
    return f"has no crossing on its grid ({reason})"


def standing_block() -> str:
    """docs/convergence.md's "What the package stands behind, and why"."""
    c = _Convergence(_json("convergence.json"))
    paper, top = c.paper, c.top
    six, high = c.stance[paper], c.stance[top]
    bands = {d: c.band(c.stance[d]) for d in c.rich}
    every = [v for b in bands.values() for v in b]
    shift = abs(_t(c.family("torque rate", top)) - _t(high))
    change = c.rate_change(top)
    rich = [_t(c.stance[d]) for d in c.rich]
    if shift >= SHARP_SHIFT and change < 0.01:
        text = (
            "The robust finding is that **the walk-to-run transition speed is not a sharp "
            "prediction of this model.** Near the crossing the two cost curves are almost "
            f"parallel: at degrees {c.rich[0]}{DASH}{c.rich[-1]} the walking and running cots at "
            f"2 m/s differ by {_span([_gap(c.stance[d]['at_2']) * 100 for d in c.rich], '.0f')} "
            f"%, but they stay within {_pct(PARALLEL_WITHIN, 'g')} of each other over a band of "
            f"{_span([max(b) - min(b) for b in bands.values()], '.1f')} m/s around the crossing "
            f"({_span(every, '.1f')} m/s; at degree {paper} the band is "
            f"{_span(c.band(six), '.1f')} m/s), so a change of the parametrization or of the "
            "cost that moves either cot by a fraction of a per cent moves the crossing by "
            f"tenths of a m/s (the torque rate bound at degree {top} changes the 2 m/s cots by "
            f"under {_below(change)} and the crossing by {shift:.2f} m/s)."
        )
    else:
        text = (
            "The walk-to-run transition speed of this model does not hinge on the details: the "
            f"torque rate bound at degree {top} changes the 2 m/s cots by under "
            f"{_below(change)} and the crossing by {shift:.2f} m/s."
        )
    text += (
        f" The number to quote for the paper's problem is **{_ts(six, '.2f')} m/s at the "
        "paper's parametrization** (reproducible, and the one the paper's "
        f"{c.doc['paper_transition']:.2f} m/s is to be compared with). The larger Bézier "
        f"parametrizations put it {'lower' if max(rich) < _t(six) else 'elsewhere'}, "
        f"**{_span(rich, '.2f')} m/s for stance degrees {c.rich[0]}{DASH}{c.rich[-1]}** "
        f"({_ts(c.family('torque rate', top), '.2f')} m/s at degree {top} with an actuator's "
        "torque rate bound)"
    )
    limit, at_2 = c.limit, c.limit["at_2"]
    gap = _gap(at_2) if {"walking", "running"} <= set(at_2) else None
    gap_text = "" if gap is None else (
        f"puts running {'only ' if gap < _gap(high['at_2']) else ''}{_pct(gap)} below walking "
        f"at 2 m/s (degree {top}: {_pct(_gap(high['at_2']))})"
    )  # fmt: skip
    if limit.get("transition"):
        worst, met, n = c.limit_mesh()
        t = limit["transition"]
        sure = worst is not None and met == n
        text += (
            ". The collocation limit, which bounds every degree, gives the parametrization-free "
            f"{'number' if sure else 'estimate'}: **{t['speed']:.2f} m/s** (between "
            f"{t['between'][0]:g} and {t['between'][1]:g} m/s; {_mesh_verdict(c)}"
            + (", so it is converged in the mesh" if sure else ", so it is an estimate")
            + f"; {_starts_clause(limit)})"
            + (f", and {gap_text}" if gap_text else "")
            + "."
        )
    else:
        unconverged = not (c.transition_converged() and c.cot_converged())
        text += (
            (", but that is not a converged, parametrization-free value: " if unconverged else "; ")
            + (
                "the Bézier cot still falls at degree " + str(top) + ", and "
                if not c.cot_converged()
                else ""
            )
            + "the collocation limit, which bounds every degree, "
            + (gap_text + " and " if gap_text else "")
            + _limit_crossing_state(c)
            + "."
        )
    ordered = [d for d in sorted(c.stance) if _gap(c.stance[d]["at_2"]) > 0]
    start = next(
        (d for d in sorted(c.stance) if all(e in ordered for e in c.stance if e >= d)), None
    )
    if start is not None:
        text += (
            f" What holds at every degree from {start} up"
            + (" and in the collocation" if gap is not None and gap > 0 else "")
            + " is the ordering at 2 m/s: running is cheaper than walking there."
        )
    return _wrap(text)


def _mesh_clause(change: float | None) -> str:
    """What one gait's mesh rule says, between its cot and the comparison that follows."""
    from planar_biped.collocation.optimize import MESH_TOLERANCE

    if change is None:
        return " (its mesh change N → 2N is not recorded in convergence.json),"
    if change <= MESH_TOLERANCE:
        agree = "exactly" if change == 0 else f"to 1e{math.ceil(math.log10(change))}"
        return f" (mesh rule met: the cot at N and 2N intervals agree {agree}),"
    return (
        f", its mesh rule *not* met (N and 2N differ by {_pct(change, '.2f')}), so this is an "
        f"estimate to {_pct(change)},"
    )


def _bullet(text: str) -> str:
    """One list item wrapped as the page wraps its prose, its lines indented under it."""
    return (
        "\n".join(
            "  " + line if k else "- " + line for k, line in enumerate(_wrap(text).splitlines())
        )
        + "\n"
    )


def _unfinished(c: _Convergence) -> list[str]:
    """What of the collocation stage did not finish, as noun phrases."""
    from planar_biped.study.convergence_limit import LIMIT_SPEEDS

    out = []
    if not c.limit.get("transition") and (c.limit.get("transition_reason") or "").startswith(
        "not finished"
    ):
        solved = sum(len(p) for p in (c.limit.get("curves") or {}).values()) or len(c.limit["at_2"])
        out.append(
            f"the collocation's own crossing "
            f"({2 * len(c.limit.get('speeds') or LIMIT_SPEEDS) - solved} more solves, "
            "minutes each)"
        )
    missing: dict[str, list[str]] = {}
    for family, variant in c.variants.items():
        for gait in ("walking", "running"):
            if gait not in variant["at_2"]:
                missing.setdefault(gait, []).append(family)
    for gait, families in missing.items():
        out.append(
            f"the {gait} variants" if len(families) == len(c.variants)
            else f"the {gait} {' and '.join(families)} variant"
        )  # fmt: skip
    return out


def limit_block() -> str:
    """docs/convergence.md's "The collocation limit": what the free optima cost and how, from
    docs/convergence.json's collocation entries beside the Bézier degrees'."""
    from planar_biped.collocation.optimize import MESH_TOLERANCE
    from planar_biped.model.robot import RobotSpec
    from planar_biped.study.convergence import ACTUATOR_RATE, BRAKING_COST

    c = _Convergence(_json("convergence.json"))
    top, paper = c.top, c.paper
    at_2, high = c.limit["at_2"], c.stance[top]["at_2"]
    gaits = [g for g in ("walking", "running") if g in at_2]
    both = "both gaits" if len(gaits) == 2 else " and ".join(gaits) or "no gait"
    stopped = (c.limit.get("transition_reason") or "").startswith("not finished")
    if c.limit.get("curves"):
        from planar_biped.study.convergence_limit import LIMIT_SPEEDS

        grid = c.limit.get("speeds") or c.limit_grid()
        points = 2 * len(c.limit.get("speeds") or LIMIT_SPEEDS)
        solved = sum(len(p) for p in c.limit["curves"].values())
        intro = (
            f"It solved {solved} of the {points} points of its collocation "
            f"sweep (`convergence/collocation/`, {grid[0]:.1f}{DASH}{grid[-1]:.1f} m/s)"
            + (" before this run was stopped for time" if stopped else "")
            + "; the lines above, the figure and the table below summarize its gait files "
            "(`convergence/collocation/gaits/walking_2.000.json`, ...) by "
            "`planar_biped.study.convergence_limit.collocation_limit`:"
        )
    else:
        intro = (
            f"It solved {both} at 2 m/s"
            + (" before this run was stopped for time" if stopped else "")
            + "; the lines above and the figure summarize their files "
            "(`convergence/collocation*/walking_2.000.json`, ...) by "
            "`planar_biped.study.convergence_limit.collocation_limit` with `crossing=False`:"
        )
    out = [_wrap(
        "A direct collocation in time with free torques (`planar_biped.collocation`, the "
        "command's last stage, after the sweeps) contains every Bézier degree, so its cot "
        "bounds them all from below. " + intro
    ), ""]  # fmt: skip
    paper_cot = c.stance[paper]["at_2"]
    for k, gait in enumerate(gaits):
        m = at_2[gait]
        text = (
            f"{gait} costs **{m['cot']:.4f}**{_mesh_clause(m.get('mesh_change'))} "
            f"{_pct(1 - m['cot'] / high[gait]['cot'], '.0f')} below degree {top}'s "
            f"{high[gait]['cot']:.4f}"
        )
        if k == 0:
            text += (
                f" and {_pct(1 - m['cot'] / paper_cot[gait]['cot'], '.0f')} below the paper's "
                "parametrization"
            )
        out.append(_bullet(text + (";" if k < len(gaits) - 1 else ".")))
    for gait in (g for g in ("walking", "running") if g not in at_2):
        out.append(_bullet(f"{gait}: not solved ({c.limit['reasons'].get(gait, '')})."))
    if gaits:
        out += ["", _spikes(c, RobotSpec.of(c.doc["robot"]).load().effort_limits,
                            ACTUATOR_RATE, BRAKING_COST, MESH_TOLERANCE)]  # fmt: skip
    return "".join(line if line else "\n" for line in out)


def _spikes(c: _Convergence, efforts, bound: float, k: float, tolerance: float) -> str:
    """The paragraph on the free optima's torque spikes, their braking and the variants."""
    top, paper = c.top, c.paper
    at_2, high = c.limit["at_2"], c.stance[top]["at_2"]
    gaits = [g for g in ("walking", "running") if g in at_2]
    effort = max(e for e in efforts if math.isfinite(e))
    peaks = [at_2[g]["u_max"] for g in gaits]
    rates = [at_2[g]["torque_rate_max"] for g in gaits]
    both = "Both free optima" if len(gaits) == 2 else f"The free {gaits[0]} optimum"
    times = sorted(r / bound for r in rates)
    factor = _span([5 * math.floor(times[0] / 5), 5 * math.ceil(times[-1] / 5)], ".0f")
    at_limit = min(peaks) >= 0.99 * effort
    text = (
        f"{both} {'drive a joint to' if at_limit else 'stay below'} the URDF's effort limit "
        f"(peak torque {' and '.join(f'{u:.1f}' for u in peaks)} N m) with torque rates of "
        f"{' and '.join(_sci(r) for r in rates)} N m/s, {factor} times the {_sci(bound, 0)} "
        f"N m/s of a real actuator (degree {top}: "
        f"{' and '.join(format(high[g]['u_max'], '.0f') for g in gaits)} N m, "
        f"{' and '.join(_sci(high[g]['torque_rate_max']) for g in gaits)} N m/s)."
    )
    variant = c.variants.get("torque rate") or {}
    rate = variant.get("at_2", {})
    spread = starts_spread(c.limit)
    fewer = variant.get("starts", 1) < c.limit.get("starts", 1)
    same = True
    for gait in (g for g in gaits if g in rate):
        v, free = rate[gait], at_2[gait]["cot"]
        change = abs(v["cot"] / free - 1)
        same = same and change <= tolerance
        # a variant solved from fewer starts than the free optimum, dearer by less than the
        # starts' spread: the difference may be the start's, not the bound's
        open_ = change > tolerance and fewer and spread is not None and change <= spread
        lead = ("The gain is not bought with those spikes" if change <= tolerance
                else "Whether part of the gain is bought with those spikes is open" if open_
                else "Part of the gain is bought with those spikes")  # fmt: skip
        text += (
            f" **{lead}:** the {gait} collocation with the torque rate bounded by "
            f"{_sci(bound, 0)} N m/s costs {v['cot']:.4f}, "
            + (
                "the same as the free one within its mesh rule"
                if change <= tolerance
                else "more than the free one"
            )
            + f" ({_pct(change, '.2f')}; rate {_sci(v['torque_rate_max'])} N m/s, peak "
            f"{v['u_max']:.0f} N m)"
            + (
                ", so the spikes are one of many equally cheap ways through a flat optimum."
                if change <= tolerance
                else f", but from one start against the free optimum's "
                f"{c.limit.get('starts', 1)}, whose local optima lie up to {_pct(spread, '.1f')} "
                "apart."
                if open_
                else "."
            )
        )
    less = all(at_2[g]["w_brake"] < high[g]["w_brake"] for g in gaits)
    text += (
        (
            " Nor is it bought with braking that eq. 6 leaves free: the free optima's w_brake ("
            if less
            else " The free optima's w_brake ("
        )
        + ", ".join(f"{at_2[g]['w_brake']:.4f} {g}" for g in gaits)
        + f") is {'below' if less else 'not all below'} the Bézier gaits' (degree {top}: "
        + ", ".join(f"{high[g]['w_brake']:.4f}" for g in gaits)
        + ")."
    )
    if len(gaits) == 2:
        gap, gap12, gap6 = _gap(at_2), _gap(high), _gap(c.stance[paper]["at_2"])
        text += (
            f" With free torques running is {'only ' if gap < min(gap12, gap6) else ''}"
            f"{_pct(abs(gap))} {'cheaper' if gap > 0 else 'dearer'} than walking at 2 m/s "
            f"(degree {top}: {_pct(gap12)}, degree {paper}: {_pct(gap6)})"
        )
        t = c.limit.get("transition")
        if t:
            below = t["speed"] < _t(c.stance[top])
            text += (
                f"; its own crossing is at {t['speed']:.2f} m/s, "
                f"{'below' if below else 'above'} degree {top}'s {_ts(c.stance[top])}."
            )
        elif gap < gap12 and _t(c.stance[top]) < _t(c.stance[paper]):
            text += (
                ", so the Bézier family's falling transition is not evidence that the "
                "parametrization-free crossing lies lower still."
            )
        else:
            text += "."
    brake = (c.variants.get("braking cost") or {}).get("at_2", {})
    bezier = c.family("braking cost", top)
    for gait in (g for g in gaits if g in brake):
        m = brake[gait]
        change = m.get("mesh_change")
        mesh = ("" if change is None
                else "mesh rule met; " if change <= tolerance
                else f"mesh rule not met, {_pct(change, '.2f')}; ")  # fmt: skip
        spiky = m["torque_rate_max"] > 10 * bound
        text += (
            f" With braking charged (k = {k:g}) the {gait} collocation costs {m['cot']:.4f} "
            f"by eq. 6 and {m['cot'] + k * m['w_brake']:.4f} charged ({mesh}Bézier degree "
            f"{top} with k = {k:g}: "
            f"{bezier['at_2'][gait]['cot'] + k * bezier['at_2'][gait]['w_brake']:.4f} charged)"
            + (
                ", its torque still at the effort limit"
                if m["u_max"] >= 0.99 * effort
                else ", its torque below the effort limit"
            )
            + f" with rates of {_sci(m['torque_rate_max'])} N m/s"
            + (
                ": charging braking energy does not remove the spikes; the rate bound does"
                + (", at no cost." if same else ".")
                if spiky
                else "."
            )
        )
    todo = _unfinished(c)
    if todo:
        said = " and ".join(todo)
        text += (
            f" {said[0].upper()}{said[1:]} did not finish in this run; the command computes "
            f"{'them' if len(todo) > 1 or todo[0].endswith('variants') else 'it'} when run "
            "again over the same folder."
        )
    return _wrap(text)


def collocation_table1_block() -> str:
    """The collocation sweep's Table 1 (docs/collocation_table1.md, a copy of the convergence
    study's ``collocation/table1.md``) and its Fig. 3a when those files are there."""
    table, figure = DOCS / "collocation_table1.md", DOCS / "collocation_fig3a.png"
    if not table.is_file():
        return (
            "The collocation sweep's Table 1 (`convergence/collocation/table1.md`): not "
            "computed yet.\n"
        )
    lines = table.read_text(encoding="utf-8").splitlines()
    title = lines[0].lstrip("# ").replace("Table 1: walking", "walking")
    start = next(k for k, line in enumerate(lines) if line.startswith("|"))
    sweep = (", its summary [collocation_sweep.json](collocation_sweep.json)"
             if (DOCS / "collocation_sweep.json").is_file() else "")  # fmt: skip
    intro = (
        f"The collocation sweep's Table 1, {title} (`convergence/collocation/table1.md`{sweep}):"
    )
    out = [_wrap(intro).rstrip("\n"), "", *lines[start:]]
    if figure.is_file():
        out += ["", "![Fig. 3a by direct collocation (free torques)](collocation_fig3a.png)"]
    return "\n".join(out) + "\n"


def claims_table_block() -> str:
    """The convergence study's claims table and its per-degree measurements
    (docs/claims_table.md, a copy of ``convergence/claims.md``, without its first line)."""
    path = DOCS / "claims_table.md"
    if not path.is_file():
        return "The claims table (`convergence/claims.md`): not computed yet.\n"
    lines = path.read_text(encoding="utf-8").splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("|"))
    return "\n".join(lines[start:]).rstrip("\n") + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "table1": table1_block,
    "headline": headline_block,
    "modules": modules_block,
    "cli": cli_block,
    "convergence": convergence_block,
    "continuation": continuation_block,
    "relations": relations_block,
    "calibration": calibration_block,
    "clearance": clearance_block,
    "maneuvers": maneuvers_block,
    "table1-intro": table1_intro_block,
    "convergence-questions": questions_block,
    "convergence-standing": standing_block,
    "convergence-limit": limit_block,
    "collocation_table1": collocation_table1_block,
    "claims_table": claims_table_block,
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
            copy_output(out, source, DOCS / target, optional=source in study.optional)


def copy_output(out: Path, source: str, target: Path, optional: bool = False) -> None:
    """Copy ``out/source`` (a path relative to the output folder, "collocation/table1.md")
    to ``target``; an optional source that the run did not write removes ``target``."""
    path = out.joinpath(*source.split("/"))
    if not path.is_file() and optional:
        if target.exists():
            target.unlink()
            print(f"removed {target.relative_to(ROOT)}: this run wrote no {source}")
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, target)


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
