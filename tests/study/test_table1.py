"""Table 1 beside the paper's: its u_max is the peak *hip* torque (the paper: "In Tab. 1 the
maximum hip torques u_max ... are listed"), so the hip column is compared with the paper and
the peak over all four joints stands beside it, n/a for the paper (issue 33)."""

from __future__ import annotations

from support.gaits import optimal_gait

from planar_biped.study.results import table1


def _rows(text: str) -> dict[tuple[str, str], dict[str, str]]:
    lines = [line for line in text.splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = {}
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[(cells[0], cells[1])] = dict(zip(header, cells, strict=True))
    return rows


def test_the_hip_column_is_the_papers_and_the_peak_over_all_joints_is_ours() -> None:
    gaits = {g: optimal_gait(g, 2.0) for g in ("walking", "running")}
    rows = _rows(table1(gaits, gaits["walking"].c_P))
    assert rows[("walking", "paper")]["u_max hip [N m]"] == "666"
    assert rows[("running", "paper")]["u_max hip [N m]"] == "248"
    assert rows[("walking", "paper")]["u_max all joints [N m]"] == "n/a"
    for name, gait in gaits.items():
        ours = rows[(name, "planar_biped")]
        hip, peak = float(ours["u_max hip [N m]"]), float(ours["u_max all joints [N m]"])
        assert hip == round(gait.metrics["u_max_hip"])
        assert hip <= peak == round(max(gait.metrics["u_max_hip"], gait.metrics["u_max_knee"]))
