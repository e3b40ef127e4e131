"""Plots: the drawn lines and bars are exactly the data they were given."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from evogait import units
from evogait.gait import MatrixGait, original_gait
from evogait.viz import plots


def _rows(run_dir):
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def test_gait_series_is_servo_degrees_of_the_gait():
    gait = original_gait()
    t, deg = plots.gait_series(gait, num_points=11)
    assert t[0] == 0.0 and t[-1] == pytest.approx(gait.period_s)
    phase = np.linspace(0.0, 1.0, 11) % 1.0
    np.testing.assert_allclose(deg, gait.values(phase) * units.DEG_PER_TICK, rtol=0, atol=1e-9)


def test_gait_series_converts_rad_gaits_to_servo_degrees():
    table = np.array([[0.0, 0.1], [-0.2, 0.3]])
    gait = MatrixGait(table=table, motor_ids=(13, 14), units="rad", period_s=2.0)
    _, deg = plots.gait_series(gait, num_points=3)
    ticks = units.rad_to_ticks(table.T, np.array([13, 14])).T
    np.testing.assert_allclose(deg[:, 0], ticks[:, 0] * units.DEG_PER_TICK)


def test_gait_plot_pairs_share_a_colour_right_solid_left_dashed():
    gait = original_gait()
    fig = plots.plot_gaits([("original", gait), ("again", gait)])
    lines = fig.axes[0].get_lines()
    assert len(lines) == len(gait.motor_ids) == 10
    by_id = dict(zip(gait.motor_ids, lines, strict=True))
    colours = set()
    for right in (9, 11, 13, 15, 17):
        r, left = by_id[right], by_id[right + 1]
        assert r.get_color() == left.get_color()
        assert r.get_linestyle() == "-" and left.get_linestyle() == "--"
        colours.add(r.get_color())
    assert len(colours) == 5
    _, deg = plots.gait_series(gait)
    np.testing.assert_array_equal(lines[0].get_ydata(), deg[0])
    assert fig.axes[0].get_xlabel() and "deg" in fig.axes[0].get_ylabel()
    assert fig.legends, "the motor legend is missing"


def test_fitness_plot_equals_the_log(tiny_run):
    rows = _rows(tiny_run)
    fig = plots.plot_fitness(rows)
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for key in ("best", "mean", "worst"):
        logged = [np.nan if r[f"{key}_fitness"] is None else r[f"{key}_fitness"] for r in rows]
        np.testing.assert_array_equal(lines[key].get_ydata(), np.array(logged))
        np.testing.assert_array_equal(lines[key].get_xdata(), np.arange(len(rows)))
    # One dotted boundary between the two stages, at the first row of stage 2.
    first2 = next(i for i, r in enumerate(rows) if r["stage"] == 2)
    marks = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert len(marks) == 1 and marks[0].get_xdata()[0] == first2 - 0.5
    assert ax.get_title() and ax.get_xlabel() and "(m)" in ax.get_ylabel()


def test_fitness_plot_leaves_gaps_for_generations_without_a_finite_fitness():
    rows = [
        {
            "stage": 1,
            "mass_kg": 0.58,
            "best_fitness": 0.1,
            "mean_fitness": 0.0,
            "worst_fitness": -1.0,
        },
        {
            "stage": 1,
            "mass_kg": 0.58,
            "best_fitness": None,
            "mean_fitness": None,
            "worst_fitness": None,
        },
    ]
    best = plots.plot_fitness(rows).axes[0].get_lines()[0].get_ydata()
    assert best[0] == 0.1 and np.isnan(best[1])


def _series(n=50, fell=False):
    t = np.arange(n) * 0.02
    p = np.stack([0.01 * np.arange(n), 0.02 * np.sin(t), 0.3 - 0.001 * np.arange(n)], axis=1)
    return plots.PathSeries("g", t, p, fell, 0.4, {"color": "tab:blue", "linestyle": "-"})


@pytest.mark.parametrize("quantity", ["distance", "y", "z"])
def test_over_time_plots_equal_p(quantity):
    s = _series(fell=True)
    fig = plots.plot_over_time([s], quantity)
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), s.time_s)
    expected = {
        "distance": np.hypot(s.p_pos[:, 0] - s.p_pos[0, 0], s.p_pos[:, 1] - s.p_pos[0, 1]),
        "y": s.p_pos[:, 1] - s.p_pos[0, 1],
        "z": s.p_pos[:, 2] - s.p_pos[0, 2],
    }[quantity]
    np.testing.assert_array_equal(line.get_ydata(), expected)
    assert "(fell)" in line.get_label()


def test_z_plot_shows_only_the_first_cycles():
    s = _series(n=100)  # 1.98 s = 4.95 cycles of 0.4 s
    line = plots.plot_over_time([s], "z", max_cycles=3).axes[0].get_lines()[0]
    assert line.get_xdata()[-1] == pytest.approx(1.2)
    assert "first 3" in plots.plot_over_time([s], "z", max_cycles=3).axes[0].get_title()


def test_bars_are_the_values_and_fallen_bars_are_hatched():
    fig = plots.plot_bars(
        ["a", "b"],
        {
            "original": [(0.5, 0.7, False), (0.2, 0.1, True)],
            "evolved": [(0.6, 0.3, False), (0.55, 0.25, False)],
        },
    )
    dist, abs_ax = fig.axes[:2]
    heights = [b.get_height() for b in dist.patches]
    assert heights == [0.5, 0.2, 0.6, 0.55]
    assert [b.get_height() for b in abs_ax.patches] == [0.7, 0.1, 0.3, 0.25]
    assert [bool(b.get_hatch()) for b in dist.patches] == [False, True, False, False]


def test_path_plot_is_x_against_y():
    s = _series()
    line = plots.plot_path([s]).axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), s.p_pos[:, 0])
    np.testing.assert_array_equal(line.get_ydata(), s.p_pos[:, 1])


def test_save_figure_writes_png_and_svg(tmp_path):
    paths = plots.save_figure(plots.plot_gaits([("o", original_gait())]), tmp_path, "g")
    assert [p.name for p in paths] == ["g.png", "g.svg"]
    img = np.asarray(Image.open(paths[0]).convert("L"), dtype=float)
    assert img.shape[0] > 300 and img.std() > 20
    assert paths[1].read_text().lstrip().startswith("<?xml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.png", "g.svg"]  # no temp left


def test_save_figure_replaces_a_figure_whole_or_not_at_all(tmp_path, monkeypatch):
    """A figure that fails to render leaves the old file as it was (evogait.atomic)."""
    fig = plots.plot_gaits([("o", original_gait())])
    (png, _svg) = plots.save_figure(fig, tmp_path, "g")
    before = png.read_bytes()

    def broken(self, fname, **kw):  # noqa: ANN001 - as Figure.savefig: dies mid-file
        half = b"\x89PNG half a file"
        fname.write(half) if hasattr(fname, "write") else Path(fname).write_bytes(half)
        raise RuntimeError("renderer died")

    monkeypatch.setattr(type(fig), "savefig", broken)
    with pytest.raises(RuntimeError, match="renderer died"):
        plots.save_figure(fig, tmp_path, "g")
    assert png.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.png", "g.svg"]
