"""One HTML report comparing several runs (``evogait compare``), e.g. the thesis' iterations."""

from __future__ import annotations

import html
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from evogait.viz import plots
from evogait.viz.page import (
    Z_CYCLES,
    Page,
    ProgressFn,
    bar_values,
    path_series,
    prepare_dir,
    reproduction_notes,
    step,
    table_row,
)
from evogait.viz.rundata import (
    GaitEntry,
    GaitResult,
    RunData,
    RunReadError,
    load_run,
    no_sample_notes,
    original_entry,
    simulate_entries,
)


def _unique_labels(runs: Sequence[RunData]) -> list[str]:
    names = [r.label for r in runs]
    return [r.run_dir.name if names.count(r.label) > 1 else r.label for r in runs]


def build_comparison(
    run_dirs: Sequence[str | Path],
    out_dir: str | Path,
    progress_fn: ProgressFn | None = None,
    *,
    allow_pickle: bool = False,
    force: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> dict:
    """One report comparing several runs (e.g. the thesis' iterations 1-4).

    Each run contributes its final (or newest) best gait and its original gait at the
    same mass, both re-simulated with that run's scenario.

    Args:
      run_dirs: two or more run directories (one works too).
      out_dir: report folder: it may hold an earlier report (replaced) and files of
        other names (kept), and is never a run directory (``viz.page.prepare_dir``).
      progress_fn: progress_fn(task, done, total).
      allow_pickle: also read legacy pickle checkpoints (trusted run directories only).
      force: replace files of the report's names in a folder that is no earlier report.
      warn_fn: told of each damaged newer checkpoint passed over (``load_run``).

    Returns:
      Same keys as build_report. Raises RunReadError (one line) for a bad run directory.
    """
    t0 = time.monotonic()
    if not run_dirs:
        raise RunReadError("no run directories given")
    runs = [load_run(d, allow_pickle=allow_pickle, warn_fn=warn_fn) for d in run_dirs]
    labels = _unique_labels(runs)
    out = Path(out_dir)
    prepare_dir(out, force)
    results: list[GaitResult] = []
    pairs: list[tuple[int, int] | None] = []
    seen: dict[tuple, int] = {}
    for k, (run, label) in enumerate(zip(runs, labels, strict=True)):
        step(progress_fn, "simulate gaits", k, len(runs))
        final = run.final
        mass = final.mass_kg if final else run.config.stages[0].mass_kg
        cfg = run.config
        # Runs with the same start gait and scenario share one original line.
        key = (cfg.search.init.gait, cfg.search.init.seconds_per_phase, mass, cfg.simulation)
        todo = [] if key in seen else [original_entry(run, mass)]
        if final is not None:
            todo.append(
                GaitEntry(
                    f"{label}: {final.label}",
                    "evolved",
                    final.gait,
                    final.mass_kg,
                    final.stage,
                    final.generation,
                    final.source,
                    final.logged,
                )
            )
        res = simulate_entries(todo, cfg)
        if key not in seen:
            seen[key] = len(results)
            results.append(res.pop(0))
        if final is not None:
            pairs.append((seen[key], len(results)))
            results.append(res[0])
        else:
            pairs.append(None)
    step(progress_fn, "simulate gaits", len(runs), len(runs))

    page = Page(out, f"evogait comparison: {', '.join(labels)}")
    page.text(
        f"<h1>{html.escape(page.title)}</h1><ul>"
        + "".join(
            f"<li><b>{html.escape(lb)}</b>: <code>{html.escape(str(r.run_dir))}</code>, "
            f"{html.escape(r.status())}</li>"
            for r, lb in zip(runs, labels, strict=True)
        )
        + "</ul>"
    )
    mismatch = reproduction_notes(results)
    for note in [n for r in runs for n in r.notes] + no_sample_notes(results):
        page.text(f"<p><em>Note: {html.escape(note)}</em></p>")
    if mismatch:
        page.text(
            "<p><strong>Warning: some gaits do not reproduce their run's logged numbers "
            "(the simulator has changed since):</strong> "
            + html.escape("; ".join(mismatch))
            + ".</p>"
        )
    rows = [table_row(r) for r in results]
    page.table(
        rows,
        "Each run's best gait and its original gait at the same mass, "
        "re-simulated with that run's scenario; fitness under each run's weights.",
    )
    num_figs = 7
    panels = [("original", runs[0].original)] + [
        (f"{lb}: {r.final.label}", r.final.gait)
        for r, lb in zip(runs, labels, strict=True)
        if r.final is not None
    ]
    page.figure(
        "gait",
        plots.plot_gaits(panels, "Gaits: servo angle over one cycle"),
        "Original gait and each run's best gait (thesis figs. 5.1-5.4).",
    )
    step(progress_fn, "plot figures", 1, num_figs)
    series = path_series(results)
    page.figure(
        "distance",
        plots.plot_over_time(series, "distance"),
        "Distance of P from its start (thesis fig. 5.5).",
    )
    page.figure(
        "y_displacement",
        plots.plot_over_time(series, "y"),
        "Sideways displacement of P (thesis fig. 5.6).",
    )
    page.figure(
        "z_displacement",
        plots.plot_over_time(series, "z", max_cycles=Z_CYCLES),
        f"Vertical displacement of P, first {Z_CYCLES} cycles (thesis fig. 5.7).",
    )
    page.figure("path", plots.plot_path(series), "Path of P seen from above.")
    step(progress_fn, "plot figures", 5, num_figs)
    done = [(lb, p) for lb, p in zip(labels, pairs, strict=True) if p is not None]
    if done:
        page.figure(
            "distance_abs",
            plots.plot_bars(
                [f"{lb}\n{results[p[1]].entry.mass_kg:.2f} kg" for lb, p in done],
                bar_values([(results[o], results[e]) for _, (o, e) in done]),
                "Distance and ABS per run",
            ),
            "Distance and ABS of each run's best gait and of the original at the "
            "same mass (thesis figs. 5.9, 5.10, 5.14).",
        )
    page.figure(
        "fitness",
        plots.plot_runs_fitness(list(zip(labels, [r.rows for r in runs], strict=True))),
        "Best fitness per generation of each run.",
    )
    step(progress_fn, "plot figures", num_figs, num_figs)
    data = {
        "runs": [str(r.run_dir) for r in runs],
        "labels": labels,
        "table": rows,
        "reproduction_notes": mismatch,
    }
    return page.finish(data, rows, t0)
