"""The convergence study's tables as markdown (``DIR/convergence.md``), from its document.

Three tables, every number taken from ``convergence.json``: per stance degree (flight 3) and
per flight degree (stance 6) the transition speed [m/s] and the 2 m/s gaits' cot (eq. 6),
braking (w_brake, the share of the step braking hard) and largest torque rate [N m/s]; the
three answers to "where is the transition" at the paper's degree and the highest one: (a) the
URDF's limits only, (b) with a torque rate bound, (c) with braking charged; and the
collocation limit where it solved.
"""

from __future__ import annotations

STANCE_HEADER = ("| setting | transition [m/s] | walking cot | running cot | walking w_brake | "
                 "running w_brake | walking hard braking | running hard braking | "
                 "walking du/dt max [N m/s] | running du/dt max [N m/s] |")  # fmt: skip


def _speed(row: dict | None) -> str:
    if not row:
        return "n/a"
    t = row.get("transition")
    return f"{t['speed']:.3f}" if t else f"none ({row.get('transition_reason', '')})"


def _cell(row: dict, gait: str, key: str, fmt: str) -> str:
    m = row["at_2"].get(gait)
    return fmt.format(m[key]) if m and key in m else "n/a"


def _setting_line(row: dict, label: str) -> str:
    cells = [_cell(row, g, "cot", "{:.4f}") for g in ("walking", "running")]
    cells += [_cell(row, g, "w_brake", "{:.4f}") for g in ("walking", "running")]
    cells += [_cell(row, g, "hard_braking_share", "{:.1%}") for g in ("walking", "running")]
    cells += [_cell(row, g, "torque_rate_max", "{:.3g}") for g in ("walking", "running")]
    return f"| {label} | {_speed(row)} | " + " | ".join(cells) + " |"


def _variants(doc: dict) -> list[str]:
    """(a), (b), (c) at each degree the variants were run at."""
    rows = doc["settings"]
    degrees = sorted({r["degree"] for r in rows if r["family"] in ("torque rate", "braking cost")})
    lines = ["| stance degree | (a) URDF limits only | (b) torque rate <= 3e4 N m/s | "
             "(c) braking charged, k = 1 (charged cost's crossing) | (c) walking / running "
             "cot + k w_brake at 2 m/s |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    for d in degrees:

        def pick(family: str, d: int = d) -> dict | None:
            return next((r for r in rows if r["family"] == family and r["degree"] == d), None)

        plain = next((r for r in rows if r["degree"] == d and r["flight_degree"] == 3
                      and not r["max_torque_rate"] and not r["braking_cost"]), None)  # fmt: skip
        brake = pick("braking cost")
        charged = "n/a"
        if brake and len(brake["at_2"]) == 2:
            k = brake["braking_cost"]
            ends = (brake["at_2"]["walking"], brake["at_2"]["running"])
            charged = " / ".join(f"{m['cot'] + k * m['w_brake']:.4f}" for m in ends)
        lines.append(f"| {d} | {_speed(plain)} | {_speed(pick('torque rate'))} | "
                     f"{_speed(brake)} | {charged} |")  # fmt: skip
    return lines


def convergence_markdown(doc: dict, command: str) -> str:
    """The study's three tables with the command that wrote them."""
    rows = doc["settings"]
    speeds = doc["speeds"]
    lines = [f"Written by `{command}` (its convergence.md); speeds {speeds[0]:g}-{speeds[-1]:g} "
             f"m/s ({len(speeds)} speeds), c_P = {doc['c_P']:g}.", "",
             "## Per Bézier degree (URDF limits only, eq. 6)", "", STANCE_HEADER,
             "|" + " --- |" * 10]  # fmt: skip
    plain = [r for r in rows if r["family"] in ("stance degree", "flight degree")]
    for r in sorted(
        plain, key=lambda r: (r["flight_degree"] != 3, r["degree"], r["flight_degree"])
    ):
        lines.append(_setting_line(r, f"stance {r['degree']} / flight {r['flight_degree']}"))
    lines += ["", "## The transition three ways", "", *_variants(doc), ""]
    variants = [r for r in rows if r["family"] in ("torque rate", "braking cost")]
    lines += ["### The variants' 2 m/s gaits (cot is eq. 6's)", "", STANCE_HEADER,
              "|" + " --- |" * 10]  # fmt: skip
    lines += [_setting_line(r, r["name"]) for r in variants]
    limit = doc.get("collocation")
    lines += ["", "## Collocation limit (free torques in time)", ""]
    if not limit:
        lines.append("not computed")
    else:
        for gait in ("walking", "running"):
            m = limit["at_2"].get(gait)
            lines.append(f"- {gait} at 2 m/s: " + (
                f"cot {m['cot']:.4f}, w_brake {m['w_brake']:.4f}, hard braking "
                f"{m['hard_braking_share']:.1%}, du/dt max {m['torque_rate_max']:.3g} N m/s"
                if m else f"not solved ({limit['reasons'].get(gait, '')})"))  # fmt: skip
        t = limit.get("transition")
        lines.append(f"- transition: {t['speed']:.3f} m/s" if t else
                     f"- transition: none ({limit.get('transition_reason', '')})")  # fmt: skip
    for family, variant in (doc.get("collocation_variants") or {}).items():
        for gait in ("walking", "running"):
            m = variant["at_2"].get(gait)
            k = 1.0 if family == "braking cost" else 0.0
            lines.append(f"- {family} variant, {gait} at 2 m/s: " + (
                f"cot {m['cot']:.4f} (cot + k w_brake {m['cot'] + k * m['w_brake']:.4f}), "
                f"du/dt max {m['torque_rate_max']:.3g} N m/s"
                if m else f"not solved ({variant['reasons'].get(gait, '')})"))  # fmt: skip
    return "\n".join(lines) + "\n"


__all__ = ["convergence_markdown"]
