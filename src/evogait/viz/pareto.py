"""The Pareto-front figure of an NSGA-II run (``evogait front --plot``, ``evogait report``).

It is drawn from ``evolve.nsga2.load_front``'s document alone (data, no simulation):
the last generation in grey, the first front coloured with each member's number (the
number ``evogait front RUN --export K`` takes), one panel per pair of objectives (the
first two objectives only when there are more than three).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from evogait.viz.plots import _style

MAX_PAIRED = 3
"""Up to this many objectives every pair gets a panel; beyond it only the first two."""


FRONT_COLOURS = tuple(f"C{k}" for k in range(10) if k != 7)
"""Matplotlib's cycle without its grey (C7), which is the last generation's colour."""


def _coincident(points: np.ndarray) -> dict[tuple[float, float], list[int]]:
    """Finite points -> the 1-based member numbers drawn there (one label per place)."""
    out: dict[tuple[float, float], list[int]] = {}
    for k, (x, y) in enumerate(points, start=1):
        if np.isfinite(x) and np.isfinite(y):
            out.setdefault((float(x), float(y)), []).append(k)
    return out


def _numbers(numbers: list[int]) -> str:
    """[3] -> '3'; [10, 11, 12] -> '10-12'; [2, 5] -> '2,5'."""
    if len(numbers) > 2 and numbers == list(range(numbers[0], numbers[-1] + 1)):
        return f"{numbers[0]}-{numbers[-1]}"
    return ",".join(map(str, numbers))


def axis_label(objective: Mapping[str, Any], axis: str) -> str:
    """An objective's axis label with its unit and which way is better.

    Args:
      objective: one entry of the front document's 'objectives' (name, direction, label).
      axis: 'x' or 'y'.
    """
    up = objective["direction"] == "maximise"
    arrow = (
        ("better →" if up else "← better") if axis == "x" else ("better ↑" if up else "better ↓")
    )
    return f"{objective['label']}, {arrow}"


def plot_front(front: Mapping[str, Any], run_name: str = "RUN") -> Figure:
    """Scatter of the last generation (grey) and its first front (coloured, numbered).

    Args:
      front: ``evolve.nsga2.load_front``'s document.
      run_name: how the caption names the run directory in its export command.

    Returns:
      The figure: one axes per panel, the front's points labelled 1, 2, ... (member
      numbers); points without a value (unusable members) are left out.
    """
    objectives = front["objectives"]
    n = len(objectives)
    pairs = list(itertools.combinations(range(n), 2)) if n <= MAX_PAIRED else [(0, 1)]
    pop = np.array(
        [[np.nan if v is None else v for v in row] for row in front["population"]["objectives"]],
        dtype=float,
    ).reshape(-1, n)
    members = front["members"]
    fm = np.array(
        [[np.nan if m["objectives"][o["name"]] is None else m["objectives"][o["name"]]
          for o in objectives] for m in members],
        dtype=float,
    ).reshape(-1, n)  # fmt: skip
    fell = np.array([bool((m["metrics"] or {}).get("fell")) for m in members], dtype=bool)
    colours = [FRONT_COLOURS[k % len(FRONT_COLOURS)] for k in range(len(members))]
    with _style():
        fig = Figure(figsize=(4.6 * len(pairs) + 0.6, 4.9), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(pairs), squeeze=False)[0])
        for ax, (i, j) in zip(axes, pairs, strict=True):
            ax.scatter(pop[:, i], pop[:, j], s=28, color="0.75", label="last generation", zorder=2)
            ax.scatter(fm[:, i], fm[:, j], s=48, c=colours, edgecolors="black", linewidths=0.6,
                       label="first front", zorder=3)  # fmt: skip
            ax.scatter(fm[fell, i], fm[fell, j], s=22, marker="x", color="black", linewidths=1.0,
                       label="fell", zorder=4)  # fmt: skip
            for (x, y), numbers in _coincident(fm[:, [i, j]]).items():
                ax.annotate(_numbers(numbers), (x, y), xytext=(5, 4), textcoords="offset points",
                            fontsize=9, zorder=5)  # fmt: skip
            ax.set_xlabel(axis_label(objectives[i], "x"))
            ax.set_ylabel(axis_label(objectives[j], "y"))
        axes[0].legend(loc="best", fontsize=8)
        more = "" if n <= MAX_PAIRED else f" (first two of {n} objectives)"
        fig.suptitle(
            f"Pareto front: stage {front['stage']} ({front['mass_kg']:.2f} kg), generation "
            f"{front['generation']}, {len(members)} of {len(pop)} on the first front{more}"
        )
        # A figure-level x label: constrained layout keeps room for it (unlike fig.text).
        fig.supxlabel(
            "Numbers are front members (x: it fell). Export member K as a gait file: "
            f"evogait front {run_name} --export K --out member_K.json",
            fontsize=9,
        )
    return fig


def report_section(page: Any, run_dir: Any, allow_pickle: bool = False) -> dict | None:
    """The report's 'Pareto front' heading, figure and export hint (NSGA-II runs).

    Args:
      page: the report's ``viz.page.Page``.
      run_dir: the run directory.
      allow_pickle: passed on to the checkpoint reader.

    Returns:
      The front document shown, or None (a note on the page) when there is none yet.
    """
    import html

    from evogait.evolve.nsga2 import FrontError, load_front

    page.text("<h2>Pareto front</h2>")
    try:
        doc = load_front(run_dir, allow_pickle=allow_pickle)
    except FrontError as exc:
        page.text(f"<p>No Pareto front to show: {html.escape(str(exc))}</p>")
        return None
    names = ", ".join(f"{o['name']} ({o['direction']})" for o in doc["objectives"])
    page.figure(
        "pareto",
        plot_front(doc, str(run_dir)),
        f"NSGA-II objectives: {names}. Grey: the last generation ({doc['checkpoint']}); "
        "coloured and numbered: its first front. List the front with 'evogait front "
        "RUN_DIR'; write member K as a gait file with 'evogait front RUN_DIR --export K "
        "--out member_K.json'.",
    )
    return doc


__all__ = ["axis_label", "plot_front", "report_section"]
