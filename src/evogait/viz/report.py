"""The HTML report of one run (``evogait report``): thesis chapter-5 figures, table, video.

A report folder holds ``index.html``, every figure as PNG and SVG, the video, the shown
gait files and ``data.json`` (the table's raw numbers). Everything is built from the run
directory alone, so finished, running and crashed runs all get a report.
"""

from __future__ import annotations

import html
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from evogait.atomic import atomic_write_bytes
from evogait.viz import plots
from evogait.viz.compare import build_comparison
from evogait.viz.page import (
    TABLE_COLUMNS,
    Z_CYCLES,
    Page,
    ProgressFn,
    bar_values,
    format_cell,
    path_series,
    prepare_dir,
    reproduction_notes,
    step,
    table_row,
)
from evogait.viz.robustness import (
    RobustnessResult,
    check_trials,
    describe_ranges,
    plot_input,
    run_ranges,
    run_robustness,
    section_data,
    table_html,
)
from evogait.viz.rundata import (
    GaitEntry,
    GaitResult,
    RunData,
    load_run,
    no_sample_notes,
    original_entry,
    simulate_entries,
)

if TYPE_CHECKING:
    from evogait.robust import RandomiseConfig


def _copy_gaits(run: RunData, out: Path, entries: Sequence[GaitEntry]) -> list[str]:
    """Copy (or, for a checkpoint's best so far, write) the shown gait files; their names."""
    from evogait.gait import save_gait

    (out / "gaits").mkdir(exist_ok=True)
    names = []
    for e in entries:
        if e.source.startswith("checkpoints/"):
            name = f"stage{e.stage}_best_so_far_gen{e.generation}.json"
            save_gait(
                e.gait,
                out / "gaits" / name,
                name=name[:-5],
                meta={
                    "stage": e.stage,
                    "generation": e.generation,
                    "mass_kg": e.mass_kg,
                    "from": e.source,
                },
            )
        else:
            name = e.source
            atomic_write_bytes(out / "gaits" / name, (run.run_dir / name).read_bytes())
        names.append(name)
    if (run.run_dir / "best.json").is_file():
        atomic_write_bytes(out / "gaits" / "best.json", (run.run_dir / "best.json").read_bytes())
        names.append("best.json")
    return names


def _run_entries(run: RunData) -> tuple[list[GaitEntry], list[tuple[int, int]]]:
    """Gaits to simulate: the original at each reached stage's mass, and every best.

    Returns:
      (entries, pairs): pairs[k] = (index of original, index of best) for each best.
    """
    entries: list[GaitEntry] = []
    orig_at: dict[float, int] = {}
    pairs = []
    masses = [b.mass_kg for b in run.bests] or [run.config.stages[0].mass_kg]
    for m in masses:
        if m not in orig_at:
            orig_at[m] = len(entries)
            entries.append(original_entry(run, m))
    for b in run.bests:
        pairs.append((orig_at[b.mass_kg], len(entries)))
        entries.append(b)
    return entries, pairs


def _evaluations(cfg, rows: list[dict]) -> str:
    """How the run evaluated, and how many rollouts it logged (K per individual)."""
    total = sum(int(r.get("evaluations", r.get("num_evals", 0)) or 0) for r in rows)
    rb = cfg.robust
    if not rb.trials:
        return f"Each individual on the nominal robot: {total} evaluations logged."
    how = rb.aggregate if rb.aggregate in ("mean", "worst") else f"{rb.aggregate} {rb.level:g}"
    return html.escape(
        f"Robust evaluation: each individual on the same {rb.trials} random variants per "
        f"generation, scored by the {how} of their fitnesses minus {rb.fall_rate:g} x the "
        f"fall rate: {total} evaluations (rollouts) logged. The table and figures show "
        "the nominal robot; the logged numbers are the aggregates."
    )


def start_line(rows: list[dict]) -> str:
    """What each stage's start gait scored (``search.keep_start``: at generation 0, and in
    a robust run at its last generation too), and whether it stayed the stage's best;
    empty for a run that did not score its start."""
    parts = []
    for r in rows:
        if r.get("generation") != 0 or "start_fitness" not in r:
            continue
        stage = r["stage"]
        last = [x for x in rows if x.get("stage") == stage][-1]
        what = "the start gait" if stage == 1 else f"stage {stage - 1}'s best"
        text = f"stage {stage} ({r['mass_kg']:.2f} kg): {what} scored {_score(r)}"
        if last is not r and "start_fitness" in last:  # a robust run scores it every generation
            text += f" at generation 0, {_score(last)} at generation {last['generation']}"
        if last.get("best_is_start"):
            text += f", still the best at generation {last['generation']}"
        parts.append(text)
    if not parts:
        return ""
    return html.escape("Start gait (search.keep_start): " + "; ".join(parts) + ".")


def _score(row: dict) -> str:
    fit = row["start_fitness"]
    return "n/a (unstable)" if fit is None else f"{fit:+.4f}"


def build_report(
    run_dir: str | Path,
    out_dir: str | Path | None = None,
    progress_fn: ProgressFn | None = None,
    video: bool = True,
    *,
    allow_pickle: bool = False,
    robustness_trials: int = 0,
    force: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> dict:
    """Write the report of one run (thesis chapter 5 figures, table and video).

    Args:
      run_dir: run directory (finished, running or crashed).
      out_dir: report folder (default ``run_dir/report``, the report's own); another
        folder may hold an earlier report (replaced) and files of other names (kept),
        and is never a run directory (``viz.page.prepare_dir``).
      progress_fn: progress_fn(task, done, total) while it works.
      video: render the original | evolved MP4 (the slow part without a GPU).
      allow_pickle: also read a legacy pickle checkpoint (trusted run directories only).
      robustness_trials: random physics variants per gait of a 'Robustness' section
        (``viz.robustness``), 0..MAX_REPORT_TRIALS; 0: no such section.
      force: replace files of the report's names in a folder that is no earlier report.
      warn_fn: told of each damaged newer checkpoint passed over (``load_run``; the
        report notes them too).

    Returns:
      {'index': path of index.html, 'out_dir', 'table': rows with raw metrics,
      'figures': {stem: Figure}, 'files': written paths, 'seconds': wall time} and,
      with a robustness section, 'robustness': its ``viz.robustness.RobustnessResult``s.
      Raises RunReadError (one line) if run_dir is not a readable run.
    """
    t0 = time.monotonic()
    check_trials(robustness_trials)
    run = load_run(run_dir, allow_pickle=allow_pickle, warn_fn=warn_fn)
    ranges, own_ranges = run_ranges(run) if robustness_trials else (None, False)
    out = Path(out_dir) if out_dir is not None else run.run_dir / "report"
    # RUN_DIR/report is the report's own: the one folder of a run's tree it may write.
    prepare_dir(out, force or out_dir is None, report_of=run.run_dir)
    cfg = run.config
    entries, pairs = _run_entries(run)
    step(progress_fn, "simulate gaits", 0, len(entries))
    results = simulate_entries(entries, cfg)
    step(progress_fn, "simulate gaits", len(entries), len(entries))
    mismatch = reproduction_notes(results)
    final = results[pairs[-1][1]] if pairs else None
    final_orig = results[pairs[-1][0]] if pairs else results[0]

    page = Page(out, f"evogait report: {cfg.name}")
    stages = ", ".join(f"{s.mass_kg:.2f} kg x {s.generations}" for s in cfg.stages)
    page.text(
        f"<h1>{html.escape(page.title)}</h1><p>Run directory <code>{html.escape(str(run.run_dir))}"
        f"</code>: {html.escape(run.status())}.<br>Stages (mass x generations): {stages}; "
        f"robot {html.escape(cfg.simulation.robot)}, population {cfg.search.population_size}, "
        f"{cfg.simulation.num_cycles} gait cycles per evaluation, physics step "
        f"{cfg.simulation.sim_dt * 1000:g} ms, start gait "
        f"<code>{html.escape(cfg.search.init.gait)}"
        f"</code> ({run.original.period_s:.2f} s per cycle), {cfg.simulation.servo} servo "
        f"model. {_evaluations(cfg, run.rows)} {start_line(run.rows)}</p>"
    )
    for note in run.notes + no_sample_notes(results):
        page.text(f"<p><em>Note: {html.escape(note)}</em></p>")
    if mismatch:
        page.text(
            "<p><strong>Warning: the re-simulated gaits do not reproduce the run's "
            "logged numbers, so the simulator (model or physics) has changed since the "
            "run; the figures show the current simulator.</strong> "
            + html.escape("; ".join(mismatch))
            + ".</p>"
        )
    if final is None:
        page.text(
            "<p><strong>No stage has finished and no checkpoint has a best gait yet; "
            "only the original gait is shown.</strong></p>"
        )

    if final is not None:
        page.text(f"<p><strong>{html.escape(headline(final_orig, final))}</strong></p>")
    num_figs = 9
    step(progress_fn, "plot figures", 0, num_figs)
    page.text("<h2>Original vs evolved</h2>")
    rows = [table_row(r) for r in results]
    order = [i for pair in pairs for i in pair] or [0]
    page.table(
        [rows[i] for i in order],
        "Each gait re-simulated as the run evaluated it (same cycles, physics step, "
        "servo speed); original and evolved on the same robot mass. Fitness uses "
        "the run's weights.",
    )
    _copy_gaits(run, out, [e for e in entries if e.kind == "evolved"])
    page.text(
        "<p>Gait files: "
        + " ".join(
            f'<a href="gaits/{html.escape(n)}">{html.escape(n)}</a>'
            for n in sorted(p.name for p in (out / "gaits").iterdir())
        )
        + "</p>"
    )

    panels = [("original", run.original)]
    if final is not None:
        panels.append((f"evolved: {final.entry.label}", final.entry.gait))
    page.figure(
        "gait",
        plots.plot_gaits(panels, "Gait: servo angle over one cycle"),
        "Servo angle of each gait motor over one cycle; opposing motors of the two "
        "legs share a colour, right solid, left dashed (thesis figs. 3.4, 5.15).",
    )
    step(progress_fn, "plot figures", 1, num_figs)
    if len(run.bests) > 1:
        page.figure(
            "gait_stages",
            plots.plot_gaits([(b.label, b.gait) for b in run.bests], "Best gait of each stage"),
            "Best gait of every stage (thesis figs. 5.1-5.4).",
        )
    step(progress_fn, "plot figures", 2, num_figs)

    shown = _shown(results, pairs)
    series = path_series(shown)
    page.text("<h2>Motion of P</h2>")
    page.figure(
        "distance",
        plots.plot_over_time(series, "distance"),
        "Straight-line distance of the torso point P from its start (thesis figs. "
        "5.5, 5.13); a fallen gait's line ends at the fall (x).",
    )
    step(progress_fn, "plot figures", 3, num_figs)
    page.figure(
        "y_displacement",
        plots.plot_over_time(series, "y"),
        "Sideways displacement of P over all cycles (thesis fig. 5.6).",
    )
    step(progress_fn, "plot figures", 4, num_figs)
    page.figure(
        "z_displacement",
        plots.plot_over_time(series, "z", max_cycles=Z_CYCLES),
        f"Vertical displacement of P over the first {Z_CYCLES} cycles, as in the "
        "thesis (fig. 5.7).",
    )
    step(progress_fn, "plot figures", 5, num_figs)
    page.figure("path", plots.plot_path(series), "Path of P seen from above (start o, fall x).")
    step(progress_fn, "plot figures", 6, num_figs)
    if pairs:
        groups = [
            f"stage {results[e].entry.stage}\n{results[e].entry.mass_kg:.2f} kg" for _, e in pairs
        ]
        page.figure(
            "distance_abs",
            plots.plot_bars(
                groups,
                bar_values([(results[o], results[e]) for o, e in pairs]),
                "Distance and ABS: original vs best of each stage",
            ),
            "Distance (eq. 2.4) and accumulative backwards sway (eq. 4.3) of the "
            "original and the evolved gait at each stage's mass (thesis figs. 5.9, "
            "5.10, 5.14).",
        )
    step(progress_fn, "plot figures", 7, num_figs)

    page.text("<h2>Evolution</h2>")
    if run.rows:
        page.figure(
            "fitness",
            plots.plot_fitness(run.rows),
            "Best, mean and worst fitness of each generation; dotted lines mark the "
            "start of each stage (its robot mass).",
        )
        page.figure(
            "progress",
            plots.plot_progress(run.rows, cfg.search.population_size),
            "Distance and ABS of each generation's best individual, and how many individuals fell.",
        )
    else:
        page.text("<p>No generation has been logged yet.</p>")
    if cfg.search.strategy == "nsga2":
        from evogait.viz.pareto import report_section

        report_section(page, run.run_dir, allow_pickle)
    if cfg.search.strategy == "repertoire":
        from evogait.viz.repertoire import report_section as repertoire_section

        repertoire_section(page, run, allow_pickle)
    step(progress_fn, "plot figures", num_figs, num_figs)

    robust = None
    if robustness_trials:
        robust = run_robustness(run, robustness_trials, ranges, progress_fn)
        _robustness_section(page, robust, ranges, own_ranges, cfg.seed)

    page.text("<h2>Video</h2>")
    if video:
        page.text(_video_section(out, final_orig, final, progress_fn, page))
    else:
        page.text("<p>Video not rendered (<code>--no-video</code>).</p>")

    data = {
        "run_dir": str(run.run_dir),
        "status": run.status(),
        "table": rows,
        "z_cycles": Z_CYCLES,
        "reproduction_notes": mismatch,
    }
    if robust is not None:
        data["robustness"] = section_data(robust, ranges)
    summary = {**page.finish(data, rows, t0), "reproduction_notes": mismatch}
    if robust is not None:
        summary["robustness"] = robust
    return summary


def _robustness_section(
    page: Page,
    results: Sequence[RobustnessResult],
    ranges: RandomiseConfig,
    own_ranges: bool,
    seed: int,
) -> None:
    """The 'Robustness' heading, text, table and figure."""
    r0 = results[0].result
    cycles = f"{r0['num_cycles']} gait cycle" + ("s" if r0["num_cycles"] != 1 else "")
    where = (
        "the run's <code>[randomise]</code> ranges"
        if own_ranges
        else "the default ranges (the run's config has no <code>[randomise]</code>)"
    )
    page.text(
        f"<h2>Robustness</h2><p>Each gait on {r0['trials']} random variants of its robot "
        f"(seed {seed}, {cycles} each), drawn from {where}: "
        f"{html.escape(describe_ranges(ranges))}. A trial survives if the robot neither "
        "falls nor diverges; the interval is Wilson's 95 %; dx is the forward distance "
        "of each trial (a fallen one's up to its fall). The test is "
        "<code>evogait robustness</code>'s, on the robot, physics step and servo speed "
        "the run evaluated with.</p>"
    )
    page.text(
        table_html(
            results,
            "Survival and forward distance over the random variants; nominal dx is the "
            "gait on the unvaried robot.",
        )
    )
    page.figure(
        "robustness",
        plots.plot_robustness(plot_input(results)),
        "Left: share of trials survived with its Wilson 95 % interval. Right: dx of "
        "every trial (o survived, x fell) over a box of its quartiles and median, "
        "whiskers at p10 and p90.",
    )


def headline(original: GaitResult, evolved: GaitResult) -> str:
    """One sentence: how far each gait got on the evolved gait's robot, and whether it fell."""

    def how(r: GaitResult) -> str:
        m = r.metrics
        if m.get("unstable"):  # no physics to speak of: no distance, no fall
            return "nowhere: its simulation is unstable (see the note above)"
        fell = f", then falls at {m['time_to_fall_s']:.1f} s" if m["fell"] else " without falling"
        return f"{m['distance_m']:.3f} m (ABS {m['abs_m']:.3f} m){fell}"

    return (
        f"On the {evolved.entry.mass_kg:.2f} kg robot, over {evolved.traj.num_cycles} "
        f"cycles, the evolved gait walks {how(evolved)}; the original walks {how(original)}."
    )


def _shown(results: Sequence[GaitResult], pairs) -> list[GaitResult]:
    """Time plots: the original at the first and the last mass, and every best."""
    if not pairs:
        return list(results)
    origs = sorted({o for o, _ in pairs})
    keep = [origs[0]] + ([origs[-1]] if origs[-1] != origs[0] else [])
    return [results[i] for i in keep] + [results[e] for _, e in pairs]


def _video_section(
    out: Path,
    original: GaitResult,
    final: GaitResult | None,
    progress_fn: ProgressFn | None,
    page: Page,
) -> str:
    from evogait.robot.build import render_model
    from evogait.viz import video as vid

    clips = []
    for r, name in ((original, "original gait"), (final, "evolved gait")):
        if r is None or r.traj.num_samples == 0:  # unstable from the start: no frame
            continue
        model = render_model(r.robot)  # with the Bioloid meshes (robot/meshes.py)
        clips.append(
            vid.clip_of(
                model, r.traj, f"{name}, {r.entry.mass_kg:.2f} kg", r.metrics["time_to_fall_s"]
            )
        )
    if not clips:
        return "<p>No video: no gait shown has a single sample (see the notes above).</p>"
    info = vid.write_video(out / "video.mp4", clips, progress_fn=progress_fn)
    page.files.append(out / "video.mp4")
    what = (
        "the original (left) and the evolved gait (right)"
        if len(clips) == 2
        else clips[0].title.split(", ")[0]
    )
    return (
        f'<figure><video controls preload="metadata" src="video.mp4" width="{info["width"]}">'
        f'<a href="video.mp4">video.mp4</a></video><figcaption>{html.escape(what)} on the '
        f"{clips[-1].title.split(', ')[-1]} robot, real time, {info['fps']} fps, "
        f"{info['duration_s']:.1f} s; the camera follows the robot. A clip that ends early "
        "(fall) holds its last frame.</figcaption></figure>"
    )


__all__ = ["TABLE_COLUMNS", "build_comparison", "build_report", "format_cell", "headline"]
