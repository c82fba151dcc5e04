"""The figures say what they show: Fig. 4's parts add up to cot and carry readable names;
Fig. 3b/c names the speed and the legs."""

from __future__ import annotations

import numpy as np
from support.gaits import optimal_gait

from planar_biped.study.results import Point
from planar_biped.viz.plots import LEG_LABELS, PART_LABELS, impact_figure, parts_figure

SPEEDS = (1.8, 2.0, 2.2)  # [m/s]


def _points() -> list[Point]:
    """Three walking points with made-up but consistent parts (w_imp = w_mech+ + w_mech-)."""
    points = []
    for k, v in enumerate(SPEEDS):
        cot, w_stat, w_neg = 0.12 + 0.02 * k, 0.03, -0.08 - 0.01 * k
        metrics = {"cot": cot, "w_stat": w_stat, "w_mech_neg": w_neg}
        metrics["w_imp"] = cot - w_stat + w_neg
        points.append(Point("walking", v, True, metrics, f"gaits/walking_{v:.3f}.json", ""))
    return points


def _top_edge(collection) -> np.ndarray:
    """The largest y of a fill_between area at each of the sweep's speeds."""
    vertices = collection.get_paths()[0].vertices
    return np.array([vertices[np.isclose(vertices[:, 0], v), 1].max() for v in SPEEDS])


def test_fig4_parts_stack_up_to_cot_with_readable_labels() -> None:
    """w_stat from 0, w_mech+ on top of it up to cot; labels say what each part is."""
    points = _points()
    ax = parts_figure(points, "walking").axes[0]
    areas = {c.get_label(): c for c in ax.collections}
    cot = np.array([p.metrics["cot"] for p in points])
    w_stat = np.array([p.metrics["w_stat"] for p in points])
    assert np.allclose(_top_edge(areas[PART_LABELS["w_stat"]]), w_stat)
    assert np.allclose(_top_edge(areas[PART_LABELS["w_mech_pos"]]), cot)
    assert np.allclose(_top_edge(areas[PART_LABELS["w_mech_neg"]]), 0.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "static work" in labels[0] and any("impact loss" in t for t in labels)
    assert "Fig. 4a" in ax.get_title()


def test_fig3bc_says_the_speed_and_names_the_legs() -> None:
    """Each panel's title has the gait and speed; the legend names trunk and both legs."""
    from planar_biped.model.robot import load_robot

    gaits = {g: optimal_gait(g, 2.0) for g in ("walking", "running")}
    fig = impact_figure(gaits, load_robot("human_five_link"))
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["walking at 2.00 m/s, at touchdown", "running at 2.00 m/s, at touchdown"]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == list(LEG_LABELS)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert sum("impulse" in t and "N s" in t for t in texts) == 2
