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
    "table1-intro": table1_intro_block,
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
