"""A repertoire run's archive (strategy 'repertoire'): read, heat map, nearest cell, export.

Everything is read from the run directory: the newest intact checkpoint holds the
archive's filled cells as arrays (``evolve.state.QDState``), and it is read through the
path ``front`` and ``report`` use (``checkpoint.latest_intact``, then
``restore.check_checkpoint``, which replays the archive from its history), so a
checkpoint the run did not reach is refused. Nothing is simulated.

A cell's coordinates are its grid index per axis (pyribs ``GridArchive``, row-major
over ``[search.repertoire] cells``); a descriptor beyond an axis' range lands in its
edge cell (pyribs clips), so the first and last cell of each axis are open-ended.

The heat map is drawn with matplotlib's ``pcolormesh`` over the cell boundaries, as
pyribs' ``grid_archive_heatmap`` draws its own, but without rebuilding a
``GridArchive``: one code path for 1-D (a strip), 2-D (a map) and 3-D grids (one map of
the first two axes per cell of the third, or their maximum over the third when it has
more than ``MAX_SLICES`` cells), with the colour scale fixed at the objective's range
0..1 so two runs' maps compare.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evogait.errors import InputError
from evogait.viz.rundata import RunReadError

AXIS_INFO = {
    "forward_speed": ("forward speed", "m/s", "forward_speed_m_s"),
    "turn_rate": ("turn rate", "deg/s", "turn_rate_deg_s"),
    "lateral_speed": ("lateral speed", "m/s", "lateral_speed_m_s"),
}
"""Descriptor -> (words, unit, the metric key it is measured as)."""
SIGN = {"forward_speed": "+ forward", "turn_rate": "+ left", "lateral_speed": "+ left"}
"""Which way each descriptor counts positive (axis labels)."""
MAX_SLICES = 12
"""A 3-D grid gets one panel per cell of its third axis up to this many, else one panel
of the maximum over the third axis."""
MAX_LABELLED = 100
"""Grids of at most this many cells (per panel) label each filled cell with its
coordinates."""
COLOUR_MAP = "viridis"


@dataclass(frozen=True)
class Axis:
    """One descriptor axis of the grid."""

    name: str
    """'forward_speed', 'turn_rate' or 'lateral_speed'."""
    low: float
    high: float
    cells: int

    @property
    def unit(self) -> str:
        return AXIS_INFO[self.name][1]

    @property
    def metric_key(self) -> str:
        """The metric it is measured as, e.g. 'forward_speed_m_s'."""
        return AXIS_INFO[self.name][2]

    @property
    def label(self) -> str:
        """Axis label with unit and sign, e.g. 'turn rate (deg/s, + left)'."""
        words, unit, _ = AXIS_INFO[self.name]
        return f"{words} ({unit}, {SIGN[self.name]})"

    def edges(self) -> np.ndarray:
        """(cells + 1,) cell boundaries (pyribs' ``GridArchive.boundaries``, rounded to 12
        decimals: linspace's 2.8e-17 is the boundary 0)."""
        return np.round(np.linspace(self.low, self.high, self.cells + 1), 12) + 0.0

    def cell_range(self, i: int) -> tuple[float | None, float | None]:
        """[low, high) of cell ``i``; None at an open end (edge cells hold what lies
        beyond the range)."""
        e = self.edges()
        return (None if i == 0 else float(e[i]), None if i == self.cells - 1 else float(e[i + 1]))

    def range_text(self, i: int) -> str:
        """Cell ``i``'s range as text: '-0.05..0', '<-0.1', '>=0.2', 'any'."""
        lo, hi = self.cell_range(i)
        if lo is None and hi is None:
            return "any"
        if lo is None:
            return f"<{hi:.4g}"
        if hi is None:
            return f">={lo:.4g}"
        return f"{lo:.4g}..{hi:.4g}"


@dataclass(frozen=True)
class Archive:
    """The filled cells of a repertoire, by ascending grid index, and where they are from."""

    axes: tuple[Axis, ...]
    cells: np.ndarray
    """(F,) flat grid index of each filled cell (row-major over the axes), ascending."""
    elites: np.ndarray
    """(F, N) the genome in each cell, genes 0..1023."""
    objective: np.ndarray
    """(F,) its objective: survival / (1 + servo power / power_scale_w), in (0, 1]."""
    measures: np.ndarray
    """(F, D) its measured descriptors, in the axes' units."""
    survival: np.ndarray
    """(F,) share of the rollouts it stood on."""
    power_w: np.ndarray
    """(F,) its mean servo power in W."""
    found: np.ndarray
    """(F,) the generation of its stage it was found in."""
    stage: int = 1
    """1-based stage of the checkpoint."""
    generation: int = 0
    """The checkpoint's generation within its stage."""
    mass_kg: float = 0.0
    run_dir: Path | None = None
    checkpoint: str = ""
    """The checkpoint's file name."""
    config: Any = None
    """The run's RunConfig (None for an archive built from arrays alone)."""

    @property
    def dims(self) -> tuple[int, ...]:
        return tuple(a.cells for a in self.axes)

    @property
    def num_cells(self) -> int:
        return math.prod(self.dims)

    @property
    def num_filled(self) -> int:
        return len(self.cells)

    @property
    def coverage(self) -> float:
        return self.num_filled / self.num_cells

    @property
    def qd_score(self) -> float:
        """Sum of the filled cells' objectives (as the log's ``qd_score``)."""
        return float(self.objective.sum()) if self.num_filled else 0.0

    @property
    def coords(self) -> np.ndarray:
        """(F, D) grid coordinates of each filled cell."""
        return np.stack(np.unravel_index(self.cells, self.dims), axis=1).astype(np.int64)

    def grid(self) -> np.ndarray:
        """The objective over the whole grid, shape ``dims``; NaN where empty."""
        out = np.full(self.dims, np.nan)
        out[tuple(self.coords.T)] = self.objective
        return out

    def row(self, k: int) -> dict:
        """Filled cell ``k`` as plain data (JSON-ready)."""
        c = [int(v) for v in self.coords[k]]
        return {
            "cell": c,
            "ranges": {a.name: list(a.cell_range(i)) for a, i in zip(self.axes, c, strict=True)},
            "descriptors": {
                a.metric_key: float(v) for a, v in zip(self.axes, self.measures[k], strict=True)
            },
            "objective": float(self.objective[k]),
            "survival": float(self.survival[k]),
            "power_w": float(self.power_w[k]),
            "found": int(self.found[k]),
        }

    def document(self) -> dict:
        """The archive as a JSON document (``evogait repertoire --json``)."""
        cfg = self.config
        return {
            "run_dir": None if self.run_dir is None else str(self.run_dir),
            "name": None if cfg is None else cfg.name,
            "checkpoint": self.checkpoint,
            "stage": self.stage,
            "generation": self.generation,
            "mass_kg": self.mass_kg,
            "axes": [
                {"name": a.name, "unit": a.unit, "low": a.low, "high": a.high, "cells": a.cells}
                for a in self.axes
            ],
            "num_cells": self.num_cells,
            "num_filled": self.num_filled,
            "coverage": self.coverage,
            "qd_score": self.qd_score,
            "cells": [self.row(k) for k in range(self.num_filled)],
        }

    def header(self) -> str:
        """One line: where the archive is from, its coverage and QD score."""
        cfg = self.config
        name = "" if cfg is None else f"{cfg.name}: "
        num_stages = "" if cfg is None else f" of {len(cfg.stages)}"
        where = f" ({self.checkpoint})" if self.checkpoint else ""
        robust = ""
        if cfg is not None and cfg.robust.trials:
            robust = f"; descriptors are medians over {cfg.robust.trials} variants"
        return (
            f"{name}stage {self.stage}{num_stages} ({self.mass_kg:.2f} kg), generation "
            f"{self.generation}{where}: {self.num_filled} of {self.num_cells} cells filled "
            f"(coverage {100 * self.coverage:.1f} %), QD score {self.qd_score:.4f}{robust}"
        )

    def title(self) -> str:
        """The heat map's title: run, stage, generation, coverage, QD score."""
        of = "" if self.config is None else f" of {self.config.name}"
        return (
            f"Repertoire{of}\nstage {self.stage} ({self.mass_kg:.2f} kg), generation "
            f"{self.generation}: {self.num_filled} of {self.num_cells} cells "
            f"({100 * self.coverage:.1f} %), QD score {self.qd_score:.3f}"
        )


def axes_of(rep: Any) -> tuple[Axis, ...]:
    """The grid's axes of a ``[search.repertoire]`` section."""
    return tuple(
        Axis(d, float(lo), float(hi), int(c))
        for d, (lo, hi), c in zip(rep.descriptors, rep.ranges(), rep.cells, strict=True)
    )


def load_archive(
    run_dir: str | Path,
    *,
    allow_pickle: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> Archive:
    """The archive of a repertoire run's newest intact checkpoint, checked as resume
    checks it (its arrays replay from its history, bit for bit).

    Args:
      run_dir: a run directory of strategy 'repertoire' (finished, running or crashed).
      allow_pickle: also read a legacy pickle checkpoint (trusted run directories only).
      warn_fn: told of each damaged newer checkpoint passed over (``newest_checked``).

    Returns:
      The Archive (possibly empty: ``require_filled``). Raises RunReadError (one line)
      for a missing directory, a run of another strategy, a run without a checkpoint
      yet, or a checkpoint that is damaged or not one the run reached.
    """
    from evogait.evolve.restore import newest_checked

    cfg, _, path, data, state = newest_checked(
        run_dir, "repertoire", "repertoire", RunReadError, allow_pickle, warn_fn
    )
    stage = int(data["stage"])
    return Archive(
        axes_of(cfg.search.repertoire),
        state.cells,
        state.elites,
        state.objective,
        state.measures,
        state.survival,
        state.power_w,
        state.found,
        stage=stage + 1,
        generation=int(data["generation"]),
        mass_kg=float(cfg.stages[stage].mass_kg),
        run_dir=run_dir,
        checkpoint=f"checkpoints/{path.name}",
        config=cfg,
    )


def require_filled(archive: Archive) -> None:
    """Raise RunReadError (one line) for an archive without a filled cell."""
    if not archive.num_filled:
        where = archive.checkpoint or "the archive"
        raise RunReadError(
            f"{where}: the archive is empty (stage {archive.stage}, generation "
            f"{archive.generation}): no gait has entered a cell yet (each one fell, broke "
            "the physics or stood on too few variants)"
        )


def cell_text(coords: Sequence[int]) -> str:
    """(2, 3) -> '2,3': how ``--cell`` takes it."""
    return ",".join(str(int(c)) for c in coords)


def find_cell(archive: Archive, coords: Sequence[int]) -> int:
    """Row of the filled cell at grid coordinates ``coords``.

    Raises InputError (one line, naming `cell`) for the wrong number of coordinates, a
    cell outside the grid, or an empty cell.
    """
    names = ", ".join(a.name for a in archive.axes)
    if len(coords) != len(archive.axes):
        raise InputError(
            f"`cell` {cell_text(coords)}: the grid has {len(archive.axes)} axes ({names}), "
            f"so give {len(archive.axes)} coordinates"
        )
    if any(not 0 <= c < a.cells for c, a in zip(coords, archive.axes, strict=True)):
        bounds = ", ".join(f"{a.name} 0..{a.cells - 1}" for a in archive.axes)
        raise InputError(f"`cell` {cell_text(coords)} is outside the grid ({bounds})")
    flat = int(np.ravel_multi_index(tuple(int(c) for c in coords), archive.dims))
    k = int(np.searchsorted(archive.cells, flat))
    if k == archive.num_filled or archive.cells[k] != flat:
        ranges = ", ".join(
            f"{a.name} {a.range_text(c)} {a.unit}"
            for a, c in zip(archive.axes, coords, strict=True)
        )
        raise InputError(
            f"`cell` {cell_text(coords)} ({ranges}) is empty; {archive.num_filled} cells "
            "are filled (list them with evogait repertoire RUN_DIR)"
        )
    return k


def nearest_cell(archive: Archive, target: Mapping[str, float]) -> tuple[int, float]:
    """The filled cell whose measured descriptors lie nearest ``target``.

    Distance is Euclidean over the grid's axes, each axis divided by the width of its
    range (so a speed of 0.1 m/s and a turn of 12 deg/s weigh as their share of their
    axes); ties go to the lower grid index.

    Args:
      archive: a non-empty archive.
      target: the requested behaviour, one value per axis by descriptor name (e.g.
        {'forward_speed': 0.1, 'turn_rate': 0.0}), in the axes' units.

    Returns:
      (row, distance in range widths). Raises InputError for a descriptor that is not
      an axis of the grid, or an axis not given.
    """
    names = [a.name for a in archive.axes]
    extra = [n for n in target if n not in names]
    missing = [n for n in names if n not in target]
    if extra or missing:
        what = f"has no {extra[0]} axis" if extra else f"also needs {missing[0]}"
        raise InputError(f"this run's grid ({', '.join(names)}) {what}")
    require_filled(archive)
    q = np.array([float(target[n]) for n in names])
    width = np.array([a.high - a.low for a in archive.axes])
    d = np.sqrt((((archive.measures - q) / width) ** 2).sum(axis=1))
    k = int(np.argmin(d))  # the first of equals: cells are ascending
    return k, float(d[k])


def cell_gait(archive: Archive, k: int):  # noqa: ANN201 - a Gait
    """The gait in filled cell ``k``, decoded as the runner decodes it."""
    from evogait.evolve.problem import make_run_problem, start_gait

    problem = make_run_problem(archive.config, start_gait(archive.config))
    return problem.decode(archive.elites[k][None, :])


def export_meta(archive: Archive, k: int, requested: Mapping[str, float] | None = None) -> dict:
    """The gait file's meta of filled cell ``k``: run, seed, stage, mass, cell, measured
    descriptors, objective, survival, power, how it was simulated, 'repertoire': True."""
    cfg, row = archive.config, archive.row(k)
    sim = cfg.simulation
    meta: dict[str, Any] = {
        "run": cfg.name,
        "run_dir": str(archive.run_dir),
        "seed": cfg.seed,
        "stage": archive.stage,
        "mass_kg": archive.mass_kg,
        "generation": row["found"],
        "checkpoint": archive.checkpoint,
        "repertoire": True,
        "cell": row["cell"],
        "cell_ranges": row["ranges"],
        "descriptors": row["descriptors"],
        "objective": row["objective"],
        "survival": row["survival"],
        "power_w": row["power_w"],
        "robust_trials": cfg.robust.trials,
    }
    if sim.duration_s is not None:
        meta["duration_s"] = sim.duration_s
    else:
        meta["num_cycles"] = sim.num_cycles
    if requested is not None:
        meta["requested"] = {AXIS_INFO[n][2]: float(v) for n, v in requested.items()}
    return meta


def export_cell(
    archive: Archive, k: int, path: str | Path, requested: Mapping[str, float] | None = None
) -> Path:
    """Write filled cell ``k``'s gait as a gait file (``gait.save_gait``) with
    ``export_meta``; the path is the caller's to check (``outputs.check_output``)."""
    from evogait.gait import save_gait

    name = f"{archive.config.name} repertoire cell {cell_text(archive.coords[k])}"
    return save_gait(
        cell_gait(archive, k), path, name=name, meta=export_meta(archive, k, requested)
    )


# -- the heat map ------------------------------------------------------------------------


def _panel(ax, archive: Archive, values: np.ndarray, rows: np.ndarray, image) -> Any:
    """One 1-D strip or 2-D map of ``values`` (the first one or two axes) with the
    filled cells ``rows`` (of the archive) marked by a dot at their measured descriptors
    and labelled with their coordinates."""
    xa = archive.axes[0]
    xe = xa.edges()
    one_d = len(archive.axes) == 1
    ye = np.array([0.0, 1.0]) if one_d else archive.axes[1].edges()
    grid = values[None, :] if one_d else values.T  # pcolormesh: rows are y
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(grid), cmap=COLOUR_MAP, vmin=0.0,
                         vmax=1.0, **image)  # fmt: skip
    ax.set_facecolor("white")
    ax.grid(False)
    for x in xe:
        ax.axvline(x, color="0.85", linewidth=0.6, zorder=0.5)
    for y in ye:
        ax.axhline(y, color="0.85", linewidth=0.6, zorder=0.5)
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xlabel(xa.label)
    if one_d:
        ax.set_yticks([])
    else:
        ax.set_ylabel(archive.axes[1].label)
    if not len(rows):
        return mesh
    pts = archive.measures[rows]
    x = np.clip(pts[:, 0], xe[0], xe[-1])  # beyond the range: drawn at the edge, its cell
    y = np.full(len(rows), 0.3) if one_d else np.clip(pts[:, 1], ye[0], ye[-1])
    ax.scatter(x, y, s=10, color="black", edgecolors="white", linewidths=0.5, zorder=3,
               clip_on=False)  # fmt: skip
    if values.size <= MAX_LABELLED:  # coordinates in each cell's top left corner
        for k in rows:
            c = archive.coords[k]
            corner = (xe[c[0]], 1.0 if one_d else ye[c[1] + 1])
            dark = archive.objective[k] < 0.55  # viridis: dark below about the middle
            ax.annotate(cell_text(c), corner, xytext=(2, -2), textcoords="offset points",
                        ha="left", va="top", fontsize=7, color="white" if dark else "black",
                        zorder=4)  # fmt: skip
    return mesh


def plot_archive(archive: Archive, title: str | None = None) -> Any:
    """Heat map of the grid coloured by each cell's objective (0..1), empty cells blank.

    1-D grids are a strip, 2-D a map (first axis across, second up), 3-D one map of the
    first two axes per cell of the third (at most ``MAX_SLICES``; beyond that one map of
    the maximum over the third axis). A dot marks each gait's measured descriptors and a
    label its cell coordinates (``--cell``), on grids of at most ``MAX_LABELLED`` cells.

    Args:
      archive: the archive (``load_archive``, or one built from arrays).
      title: the figure's title (default: the archive's header without the run name).

    Returns:
      A matplotlib Figure; its axes are the panels, then the colour bar's.
    """
    from matplotlib.figure import Figure

    from evogait.viz.plots import _style

    grid = archive.grid()
    rows = np.arange(archive.num_filled)
    d = len(archive.axes)
    panels: list[tuple[str, np.ndarray, np.ndarray]] = []
    if d < 3:
        panels.append(("", grid, rows))
    elif archive.axes[2].cells <= MAX_SLICES:
        za = archive.axes[2]
        for s in range(za.cells):
            title_s = f"{AXIS_INFO[za.name][0]} {za.range_text(s)} {za.unit} (cell {s})"
            panels.append((title_s, grid[:, :, s], rows[archive.coords[:, 2] == s]))
    else:
        za = archive.axes[2]
        top = np.fmax.reduce(grid, axis=2)  # NaN only where the whole column is empty
        best: dict[tuple[int, int], int] = {}  # each column's best cell (the first of equals)
        for k in rows:
            ij = (int(archive.coords[k, 0]), int(archive.coords[k, 1]))
            if ij not in best and archive.objective[k] == top[ij]:
                best[ij] = int(k)
        best_rows = np.array(sorted(best.values()), dtype=int)
        panels.append((f"maximum over {AXIS_INFO[za.name][0]}", top, best_rows))
    num_cols = min(len(panels), 4)
    num_rows = math.ceil(len(panels) / num_cols)
    width = 4.4 * num_cols + 1.4 if d > 1 else 9.0
    height = 3.6 * num_rows + 0.9 if d > 1 else 3.2
    with _style():
        fig = Figure(figsize=(width, height), layout="constrained")
        axes = np.atleast_1d(fig.subplots(num_rows, num_cols, squeeze=False).ravel())
        image = {"rasterized": archive.num_cells > 2000}
        mesh = None
        for ax, (sub, values, sub_rows) in zip(axes, panels, strict=False):
            mesh = _panel(ax, archive, values, sub_rows, image)
            if sub:
                ax.set_title(sub, fontsize=10)
        for ax in axes[len(panels) :]:
            ax.set_visible(False)
        scale = "" if archive.config is None else (
            f" / {archive.config.search.repertoire.power_scale_w:g} W"
        )  # fmt: skip
        bar = fig.colorbar(mesh, ax=list(axes[: len(panels)]), shrink=0.9)
        bar.set_label(f"objective\nsurvival / (1 + power{scale or ' / scale'})")
        fig.suptitle(title or archive.title(), fontsize=12)
    return fig


# -- the report --------------------------------------------------------------------------


def report_section(page: Any, run: Any, allow_pickle: bool = False) -> Archive | None:
    """The report's 'Repertoire' heading, heat map and QD-score / coverage figure.

    Args:
      page: the report's ``viz.page.Page``.
      run: the run (``viz.rundata.RunData``: its directory, config and log rows).
      allow_pickle: passed on to the checkpoint reader.

    Returns:
      The Archive shown, or None (a note on the page) when there is none yet.
    """
    from evogait.viz import plots

    page.text("<h2>Repertoire</h2>")
    try:
        archive: Archive | None = load_archive(run.run_dir, allow_pickle=allow_pickle)
    except RunReadError as exc:
        page.text(f"<p>No repertoire to show: {html.escape(str(exc))}</p>")
        archive = None
    if archive is not None:
        page.text(f"<p>{html.escape(archive.header())}.</p>")
        if archive.num_filled:
            page.figure(
                "repertoire",
                plot_archive(archive),
                "Each cell of the behaviour grid coloured by the objective of the gait it "
                "holds (survival / (1 + servo power / power_scale_w)), blank where no gait "
                "has entered, with a dot at each gait's measured descriptors and its cell "
                "coordinates, which 'evogait repertoire RUN_DIR --export FILE.json --cell "
                "i,j' writes as a gait file.",
            )
        else:
            page.text("<p>The archive is empty: no gait has entered a cell yet.</p>")
    rows = [r for r in run.rows if "qd_score" in r]
    if rows:
        num_cells = math.prod(run.config.search.repertoire.cells)
        page.figure(
            "qd_progress",
            plots.plot_qd_progress(rows, num_cells),
            "QD score (the sum of the filled cells' objectives) and coverage (the share "
            f"of the grid's {num_cells} cells filled) after each generation; the archive "
            "starts again at each stage.",
        )
    return archive


__all__ = [
    "AXIS_INFO",
    "Archive",
    "Axis",
    "axes_of",
    "cell_gait",
    "cell_text",
    "export_cell",
    "export_meta",
    "find_cell",
    "load_archive",
    "nearest_cell",
    "plot_archive",
    "report_section",
    "require_filled",
]
