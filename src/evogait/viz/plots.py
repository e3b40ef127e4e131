"""The thesis' chapter-5 figures as matplotlib figures (Agg, no pyplot state).

Gait plots (figs. 3.4, 5.1-5.4, 5.15), fitness over generations, distance and the y / z
displacement of P over time (figs. 5.5-5.7, 5.13), distance and ABS bars (figs. 5.9,
5.10, 5.14) and the top-down path of P. Every function takes plain data (log rows,
gaits, trajectories) and returns a ``matplotlib.figure.Figure``; ``save_figure`` writes
it as PNG and SVG. The plotted arrays are exactly the inputs (no smoothing), so tests
can read them back from the figure's lines.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import matplotlib

matplotlib.use("Agg")  # headless; figures are only ever saved to files

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from evogait import units  # noqa: E402
from evogait.atomic import atomic_write_bytes  # noqa: E402

if TYPE_CHECKING:
    from evogait.gait import Gait
    from evogait.robot.spec import RobotSpec

STYLE: dict[str, Any] = {
    "font.size": 11,
    "axes.titlesize": 13,
    "axes.labelsize": 11,
    "legend.fontsize": 9,
    "xtick.labelsize": 10,
    "ytick.labelsize": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "svg.fonttype": "none",  # keep text as text in the SVG
    "figure.dpi": 110,
}
# One colour per opposing pair (IDs 2k-1, 2k): the thesis' gait plots colour pairs alike.
PAIR_COLOURS = (
    "tab:blue",
    "tab:orange",
    "tab:red",
    "tab:green",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
)
ORIGINAL_COLOURS = ("0.15", "0.45", "0.6", "0.3")
EVOLVED_COLOURS = (
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
)


@contextlib.contextmanager
def _style() -> Iterator[None]:
    with matplotlib.rc_context(cast(Any, STYLE)):
        yield


def figure_bytes(fig: Figure, suffix: str) -> bytes:
    """``fig`` rendered in the house style as PNG, SVG or PDF bytes (``suffix`` '.png',
    '.svg' or '.pdf'; none: PNG, as matplotlib's own default)."""
    buf = io.BytesIO()
    with _style():
        fig.savefig(
            buf, format=suffix.lower().lstrip(".") or "png"
        )  # constrained layout fits legends
    return buf.getvalue()


def write_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (its suffix names the format), rendered in memory first and
    then replaced whole (``evogait.atomic``): a crash leaves the old file or the new one."""
    return atomic_write_bytes(path, figure_bytes(fig, Path(path).suffix))


def save_figure(fig: Figure, out_dir: str | Path, stem: str) -> list[Path]:
    """Write ``fig`` as ``<stem>.png`` and ``<stem>.svg`` in ``out_dir``.

    Returns:
      The two paths (PNG first).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [write_figure(fig, out / f"{stem}{suffix}") for suffix in (".png", ".svg")]


# -- gait plots --------------------------------------------------------------------------


def gait_series(gait: Gait, num_points: int = 241) -> tuple[np.ndarray, np.ndarray]:
    """One cycle of a gait as servo angles.

    Args:
      gait: any evogait gait.
      num_points: samples over the cycle, both ends included.

    Returns:
      (time_s (n,) from 0 to period_s, angle_deg (num_motors, n)): the AX-12 position
      in degrees (0-300 deg over ticks 0-1023, the thesis' 'motor degrees').
    """
    phase = np.linspace(0.0, 1.0, num_points)
    ids, robot = np.array(gait.motor_ids), gait.spec
    rad = units.to_rad(np.asarray(gait.values(phase % 1.0)).T, gait.units, ids, robot=robot)
    ticks = units.rad_to_ticks(rad, ids, robot=robot).T
    return phase * float(gait.period_s), ticks * units.DEG_PER_TICK


def _motor_style(motor_id: int, motor_ids: Sequence[int]) -> dict:
    """Opposing pair (2k-1, 2k) in one colour; right (odd ID) solid, left dashed.

    Pairs are coloured in the order they appear among the gait's motors, so the leg
    gait (9-18) gets blue, orange, red (knees, as in the thesis), green, purple.
    """
    pairs = sorted({(i - 1) // 2 for i in motor_ids})
    colour = PAIR_COLOURS[pairs.index((motor_id - 1) // 2) % len(PAIR_COLOURS)]
    return {"color": colour, "linestyle": "-" if motor_id % 2 else "--"}


def _motor_label(motor_id: int, robot: RobotSpec) -> str:
    """'13 R knee': the ID and its joint name in ``robot``."""
    (index,) = robot.index([motor_id])
    name = robot.joint_names[index]
    side = "R" if name.startswith("r_") else "L"
    return f"{motor_id} {side} {name[2:].replace('_', ' ')}"


def plot_gaits(panels: Sequence[tuple[str, Gait]], suptitle: str | None = None) -> Figure:
    """Gait plots side by side: each motor's servo angle over one cycle.

    Args:
      panels: (title, gait) per panel, e.g. [("original", g0), ("evolved", g1)].
      suptitle: optional title over all panels.

    Returns:
      The figure; panel i's lines are in motor order of its gait.
    """
    n = len(panels)
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    with _style():
        fig = Figure(figsize=(5.2 * ncols + 1.8, 3.9 * nrows + 0.4), layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
        for ax, (title, gait) in zip(axes.flat, panels, strict=False):
            t, deg = gait_series(gait)
            for row, mid in enumerate(gait.motor_ids):
                ax.plot(
                    t,
                    deg[row],
                    label=_motor_label(mid, gait.spec),
                    linewidth=1.6,
                    **_motor_style(mid, gait.motor_ids),
                )
            ax.set_title(title)
            ax.set_xlabel("time in gait cycle (s)")
            ax.set_xlim(0, float(gait.period_s))
        for ax in axes[:, 0]:
            ax.set_ylabel("servo angle (deg, AX-12 0-300)")
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside right center", title="motor (ID)")
        if suptitle:
            fig.suptitle(suptitle)
    return fig


# -- generations -------------------------------------------------------------------------


def _num(rows: Sequence[dict], key: str) -> np.ndarray:
    """Column of the log as floats, None (no finite value that generation) -> NaN."""
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def _stage_marks(ax, rows: Sequence[dict]) -> None:
    """Dotted line at each stage start, labelled with its number and mass."""
    for i, r in enumerate(rows):
        if i == 0 or r["stage"] != rows[i - 1]["stage"]:
            if i > 0:
                ax.axvline(i - 0.5, color="0.4", linestyle=":", linewidth=1.2)
            ax.annotate(
                f"stage {r['stage']}: {r['mass_kg']:.2f} kg",
                (i - 0.4, 1.005),
                xycoords=("data", "axes fraction"),
                va="bottom",
                fontsize=8,
                color="0.3",
                annotation_clip=False,
            )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def plot_fitness(rows: Sequence[dict], title: str = "Fitness over generations") -> Figure:
    """Best, mean and worst fitness of every logged generation, stages marked.

    Args:
      rows: metrics.jsonl rows in order; x is the row index (generations of all stages
        in sequence). None fitness (no finite value) is drawn as a gap.

    Returns:
      The figure; its lines are best, mean, worst (label order).
    """
    x = np.arange(len(rows))
    with _style():
        fig = Figure(figsize=(8.5, 4.6), layout="constrained")
        ax = fig.subplots()
        for key, style in (
            ("best_fitness", {"color": "tab:green", "linewidth": 2.0}),
            ("mean_fitness", {"color": "tab:blue"}),
            ("worst_fitness", {"color": "tab:red", "alpha": 0.8}),
        ):
            ax.plot(
                x,
                _num(rows, key),
                marker="." if len(rows) < 60 else None,
                label=key.split("_")[0],
                **style,
            )
        _stage_marks(ax, rows)
        ax.set_xlabel("generation (all stages in sequence)")
        ax.set_ylabel("fitness (m)")
        ax.set_title(title, pad=16)
        ax.legend(loc="lower right")
    return fig


def plot_progress(rows: Sequence[dict], population_size: int | None = None) -> Figure:
    """Best individual's distance and ABS, and how many individuals fell, per generation."""
    x = np.arange(len(rows))
    with _style():
        fig = Figure(figsize=(8.5, 6.0), layout="constrained")
        top, bottom = fig.subplots(2, 1, sharex=True)
        top.plot(x, _num(rows, "best_distance_m"), color="tab:blue", label="distance (eq. 2.4)")
        top.plot(x, _num(rows, "best_abs_m"), color="tab:purple", label="ABS (eq. 4.3)")
        top.set_ylabel("best individual (m)")
        top.set_title("Best individual per generation", pad=16)
        top.legend(loc="best")
        _stage_marks(top, rows)
        bottom.bar(x, _num(rows, "num_fell"), color="tab:red", alpha=0.7, label="fell")
        if population_size:
            bottom.axhline(
                population_size,
                color="0.5",
                linestyle="--",
                linewidth=1,
                label=f"population ({population_size})",
            )
        bottom.set_ylabel("individuals")
        bottom.set_xlabel("generation (all stages in sequence)")
        bottom.set_title("Individuals that fell")
        bottom.legend(loc="best")
    return fig


def plot_qd_progress(rows: Sequence[dict], num_cells: int) -> Figure:
    """QD score and coverage of a repertoire run's archive after every generation.

    Args:
      rows: metrics.jsonl rows of a repertoire run in order (``qd_score``, ``coverage``,
        ``cells_filled``); x is the row index, stages marked.
      num_cells: cells of the grid (the coverage panel's title).

    Returns:
      The figure: QD score above, coverage in % below (one line each).
    """
    x = np.arange(len(rows))
    marker = "." if len(rows) < 60 else None
    with _style():
        fig = Figure(figsize=(8.5, 5.6), layout="constrained")
        top, bottom = fig.subplots(2, 1, sharex=True)
        top.plot(x, _num(rows, "qd_score"), color="tab:green", marker=marker, label="QD score")
        top.set_ylabel("QD score (sum of objectives)")
        top.set_title("QD score of the archive", pad=16)
        top.set_ylim(bottom=0.0)
        _stage_marks(top, rows)
        bottom.plot(x, 100.0 * _num(rows, "coverage"), color="tab:blue", marker=marker,
                    label="coverage")  # fmt: skip
        bottom.set_ylabel("cells filled (%)")
        bottom.set_ylim(bottom=0.0)
        bottom.set_xlabel("generation (all stages in sequence)")
        bottom.set_title(f"Coverage of the grid's {num_cells} cells")
    return fig


# -- trajectories ------------------------------------------------------------------------


@dataclass(frozen=True)
class PathSeries:
    """P over time for one gait, as plotted: the samples the metrics use."""

    label: str
    time_s: np.ndarray
    """(n,) s from the gait start."""
    p_pos: np.ndarray
    """(n, 3) position of P in m."""
    fell: bool
    """Whether the last sample is a fall (drawn with an x)."""
    period_s: float
    style: dict
    """Line keyword arguments (colour, line style)."""

    @property
    def empty(self) -> bool:
        """No sample: the rollout went unstable before its first (nothing to draw)."""
        return len(self.time_s) == 0

    @property
    def distance_m(self) -> np.ndarray:
        """Straight-line distance of P from its start (eq. 2.4) at each sample."""
        d = self.p_pos[:, :2] - self.p_pos[:1, :2]
        return np.hypot(d[:, 0], d[:, 1])


def series_styles(kinds: Sequence[str]) -> list[dict]:
    """Original gaits dashed in greys, evolved gaits solid in colours, in order."""
    n_orig = n_evo = 0
    out = []
    for kind in kinds:
        if kind == "original":
            out.append(
                {"color": ORIGINAL_COLOURS[n_orig % len(ORIGINAL_COLOURS)], "linestyle": "--"}
            )
            n_orig += 1
        else:
            out.append({"color": EVOLVED_COLOURS[n_evo % len(EVOLVED_COLOURS)], "linestyle": "-"})
            n_evo += 1
    return out


QUANTITIES = {
    "distance": ("Distance over time", "distance of P from its start (m)"),
    "y": ("Sideways (y) displacement of P", "y displacement of P (m, + = left)"),
    "z": ("Vertical (z) displacement of P", "z displacement of P (m)"),
}


def series_values(s: PathSeries, quantity: str) -> np.ndarray:
    """The plotted y values of ``quantity`` ('distance', 'y' or 'z') for one series."""
    if quantity == "distance":
        return s.distance_m
    axis = {"y": 1, "z": 2}[quantity]
    return s.p_pos[:, axis] - s.p_pos[:1, axis]


NO_SAMPLES = " (unstable physics: no samples)"
"""How a legend names a series without a sample, drawn as an empty line."""


def _label(s: PathSeries) -> str:
    return s.label + (NO_SAMPLES if s.empty else " (fell)" if s.fell else "")


def plot_over_time(
    series: Sequence[PathSeries],
    quantity: str,
    max_cycles: int | None = None,
    title: str | None = None,
) -> Figure:
    """Distance, y or z displacement of P over time, one line per gait (thesis 5.5-5.7).

    Args:
      series: one per gait; each ends at its fall (marked x) or at the end of the run.
      quantity: 'distance', 'y' or 'z'.
      max_cycles: show only the first cycles (the thesis showed 3 for z); None = all.
      title: overrides the default title.

    Returns:
      The figure; line i is series i (cut to the shown time window; empty for a series
      without samples, which the legend names as such).
    """
    default_title, ylabel = QUANTITIES[quantity]
    t_max = None
    period = max((s.period_s for s in series), default=1.0)
    if max_cycles is not None:
        t_max = max_cycles * period
        default_title += f" (first {max_cycles} gait cycles)"
    with _style():
        fig = Figure(figsize=(8.5, 4.6), layout="constrained")
        ax = fig.subplots()
        for s in series:
            keep = slice(None) if t_max is None else s.time_s <= t_max + 1e-9
            t, v = s.time_s[keep], series_values(s, quantity)[keep]
            ax.plot(t, v, label=_label(s), linewidth=1.5, **s.style)
            if s.fell and t.size and t.size == s.time_s.size:
                ax.plot(t[-1], v[-1], marker="x", markersize=9, mew=2, color=s.style["color"])
        ends = [float(s.time_s[-1]) for s in series if not s.empty]
        end = t_max if t_max is not None else max(ends, default=period)
        for k in range(1, int(end / period + 1e-9) + 1):
            ax.axvline(k * period, color="0.75", linewidth=0.8, zorder=0)
        if quantity != "distance":
            ax.axhline(0.0, color="0.5", linewidth=0.8)
        ax.set_xlabel("time since gait start (s; grey lines: cycle ends)")
        ax.set_ylabel(ylabel)
        ax.set_title(title or default_title)
        ax.set_xlim(0, end)
        ax.legend(loc="best")
    return fig


def plot_path(series: Sequence[PathSeries], title: str = "Path of P seen from above") -> Figure:
    """Top-down x-y path of P for each gait, start marked o, fall marked x (equal axes)."""
    with _style():
        fig = Figure(figsize=(7.5, 6.0), layout="constrained")
        ax = fig.subplots()
        for s in series:
            x, y = s.p_pos[:, 0], s.p_pos[:, 1]
            ax.plot(x, y, label=_label(s), linewidth=1.5, **s.style)
            if s.empty:
                continue
            ax.plot(x[0], y[0], marker="o", color=s.style["color"], markersize=5)
            if s.fell:
                ax.plot(x[-1], y[-1], marker="x", markersize=9, mew=2, color=s.style["color"])
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m, initial heading)")
        ax.set_ylabel("y (m, + = left)")
        ax.set_title(title)
        ax.legend(loc="best")
    return fig


# -- bars --------------------------------------------------------------------------------


def plot_bars(
    groups: Sequence[str],
    values: Mapping[str, Sequence[tuple[float | None, float | None, bool]]],
    title: str = "Distance and accumulative backwards sway",
) -> Figure:
    """Distance and ABS as grouped bars (thesis figs. 5.9, 5.10, 5.14).

    Args:
      groups: x labels, e.g. one per stage ('stage 1\\n0.58 kg') or per run.
      values: bar series name ('original', 'evolved') -> one (distance_m, abs_m, fell)
        per group; None draws no bar. Fallen gaits' bars are hatched.

    Returns:
      The figure; axes 0 is distance, axes 1 is ABS, bars in series order.
    """
    names = list(values)
    width = 0.8 / max(len(names), 1)
    x = np.arange(len(groups))
    with _style():
        fig = Figure(figsize=(max(6.0, 1.6 * len(groups) + 3.5), 4.6), layout="constrained")
        axes = fig.subplots(1, 2)
        colours = series_styles(["original" if n == "original" else "evolved" for n in names])
        for k, (ax, what, unit) in enumerate(
            ((axes[0], "Distance", "distance (m)"), (axes[1], "ABS", "ABS (m)"))
        ):
            for j, name in enumerate(names):
                raw = [v[0] if k == 0 else v[1] for v in values[name]]
                vals = [np.nan if x is None else float(x) for x in raw]
                fell = [v[2] for v in values[name]]
                bars = ax.bar(
                    x + (j - (len(names) - 1) / 2) * width,
                    vals,
                    width * 0.95,
                    label=name,
                    color=colours[j]["color"],
                    alpha=0.6 if name == "original" else 0.9,
                )
                for bar, f in zip(bars, fell, strict=True):
                    if f:
                        bar.set_hatch("//")
                        bar.set_edgecolor("black")
                ax.bar_label(
                    bars,
                    labels=["" if np.isnan(v) else f"{v:.2f}" for v in vals],
                    fontsize=8,
                    padding=2,
                )
            ax.set_xticks(x, list(groups))
            ax.set_ylabel(unit)
            ax.set_title(what)
            ax.grid(axis="x", visible=False)
            ax.margins(y=0.12)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=len(names),
            title="hatched bars: the gait fell",
        )
        fig.suptitle(title)
    return fig


def plot_runs_fitness(runs: Sequence[tuple[str, Sequence[dict]]]) -> Figure:
    """Best fitness per generation of several runs, one line each (x: row index of its log)."""
    with _style():
        fig = Figure(figsize=(8.5, 4.6), layout="constrained")
        ax = fig.subplots()
        for k, (label, rows) in enumerate(runs):
            ax.plot(
                np.arange(len(rows)),
                _num(rows, "best_fitness"),
                label=label,
                color=EVOLVED_COLOURS[k % len(EVOLVED_COLOURS)],
                linewidth=1.6,
            )
        ax.set_xlabel("generation (all stages of a run in sequence)")
        ax.set_ylabel("best fitness (m)")
        ax.set_title("Best fitness over generations")
        ax.legend(loc="lower right")
    return fig


# -- robustness --------------------------------------------------------------------------


def plot_robustness(
    gaits: Sequence[Mapping[str, Any]], title: str = "Robustness on randomised physics"
) -> Figure:
    """Survival with its Wilson 95 % interval, and the distance of every trial, per gait.

    Args:
      gaits: one dict per gait: 'label', 'kind' ('original' / 'evolved'),
        'success_rate' (0..1), 'success_ci95' (lo, hi), 'dx_m' (per trial, m; None for
        a diverged rollout) and 'survived' (per trial).

    Returns:
      The figure; axes 0: one errorbar container per gait (survival in %), axes 1: a box
      per gait over its finite dx and the trials as points (o survived, x fell).
    """
    labels = [g["label"].replace(", ", "\n") for g in gaits]
    styles = series_styles([g["kind"] for g in gaits])
    x = np.arange(len(gaits))
    with _style():
        fig = Figure(figsize=(max(8.5, 1.9 * len(gaits) + 4.5), 4.8), layout="constrained")
        left, right = fig.subplots(1, 2, width_ratios=(1, 1.6))
        for i, (g, st) in enumerate(zip(gaits, styles, strict=True)):
            rate, (lo, hi) = 100 * g["success_rate"], g["success_ci95"]
            left.errorbar(
                [i], [rate], yerr=[[rate - 100 * lo], [100 * hi - rate]], fmt="o",
                color=st["color"], markersize=8, capsize=6, elinewidth=2,
            )  # fmt: skip
            left.annotate(
                f"{rate:.0f} %", (i, rate), xytext=(10, 0), textcoords="offset points",
                va="center", fontsize=9,
            )  # fmt: skip
        left.set_xticks(x, labels)
        left.set_ylim(-5, 105)
        left.set_xlim(-0.6, len(gaits) - 0.4)
        left.set_ylabel("trials survived (%, Wilson 95 % CI)")
        left.set_title("Survival")
        left.grid(axis="x", visible=False)
        dx = [np.array([np.nan if v is None else v for v in g["dx_m"]], float) for g in gaits]
        finite = [d[np.isfinite(d)] for d in dx]
        keep = [i for i, d in enumerate(finite) if d.size]
        if keep:
            boxes = right.boxplot(
                [finite[i] for i in keep], positions=x[keep], widths=0.5, whis=(10, 90),
                showfliers=False, patch_artist=True, medianprops={"color": "black"},
            )  # fmt: skip
            for patch, i in zip(boxes["boxes"], keep, strict=True):
                patch.set_facecolor(styles[i]["color"])
                patch.set_alpha(0.3)
        for i, (d, g) in enumerate(zip(dx, gaits, strict=True)):
            # Evenly spread points (no random jitter: the figure is reproducible).
            off = np.linspace(-0.18, 0.18, d.size) if d.size > 1 else np.zeros(d.size)
            alive = np.array(g["survived"], bool)
            for mask, marker in ((alive, "o"), (~alive, "x")):
                right.plot(
                    i + off[mask], d[mask], marker, color=styles[i]["color"], markersize=4,
                    alpha=0.8,
                )  # fmt: skip
        right.axhline(0.0, color="0.5", linewidth=0.8)
        legend = [Line2D([], [], marker=m, linestyle="", color="0.3") for m in "ox"]
        right.set_xticks(x, labels)
        right.set_xlim(-0.6, len(gaits) - 0.4)
        right.set_ylabel("dx per trial (m)")
        right.set_title("Distance (box: p10-p90 whiskers, quartiles, median)")
        right.grid(axis="x", visible=False)
        right.legend(legend, ["survived", "fell"], loc="best", title="trial")
        fig.suptitle(title)
    return fig
