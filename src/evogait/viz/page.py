"""What the run and comparison reports share: the HTML page, the table, plot inputs.

The page links only files in its folder, by relative path, and loads nothing from the
network (its own ``favicon.svg`` keeps a browser from asking the server for
``/favicon.ico``, a 404 outside the folder); its table cells carry ``data-key``
attributes naming the metric they show.
"""

from __future__ import annotations

import html
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from evogait.atomic import atomic_write_text
from evogait.outputs import OutputExistsError, check_output
from evogait.viz import plots
from evogait.viz.rundata import GaitResult
from evogait.walkcheck import check_of

ProgressFn = Callable[[str, int, int], None]
"""progress_fn(task, done, total)."""

Z_CYCLES = 3  # the thesis' z plot (fig. 5.7) showed the first 3 cycles only
TABLE_COLUMNS = (
    ("distance_m", "distance (m)", "{:.3f}"),
    ("dx_m", "dx (m)", "{:+.3f}"),
    ("dy_m", "dy (m)", "{:+.3f}"),
    ("abs_m", "ABS (m)", "{:.3f}"),
    ("fell", "fell", None),
    ("zmp_error_m", "ZMP error (mm)", "mm"),
    ("energy_j", "energy (J)", "{:.2f}"),
    ("heading_change_deg", "heading change (deg)", "{:+.1f}"),
    ("airborne_share", "both feet off (% of the time)", "pct"),
    ("walk_check", "walk check", None),
    ("fitness", "fitness (m)", "{:+.3f}"),
    ("logged_fitness", "fitness logged by the run (m)", "{:+.3f}"),
)
# Re-simulation reproduces a run exactly; a larger difference means the simulator changed.
REPRODUCE_TOL = 1e-9


def step(progress_fn: ProgressFn | None, task: str, done: int = 0, total: int = 1) -> None:
    """Report progress if anyone listens."""
    if progress_fn is not None:
        progress_fn(task, done, total)


def format_cell(key: str, metrics: dict) -> str:
    """Table text of one metric (the report's number formats)."""
    value = metrics.get(key)
    if key == "fell":
        return f"yes, at {metrics['time_to_fall_s']:.2f} s" if value else "no"
    if value is None:
        return "n/a"
    fmt = dict((k, f) for k, _, f in TABLE_COLUMNS)[key]
    if fmt == "mm":
        return f"{value * 1000:.1f}"
    if fmt == "pct":
        return f"{value * 100:.2f}"
    return str(value) if fmt is None else fmt.format(value)


def table_row(r: GaitResult) -> dict:
    """A table row: label, kind, mass, where the gait came from, metrics incl. logged fitness."""
    e = r.entry
    logged = {"logged_fitness": (e.logged or {}).get("fitness")}
    walk = check_of(r.traj, r.z_fall_m)  # at every physics step (evogait.walkcheck)
    checked = {}
    if walk is not None:
        verdict = "passes" if walk["passes"] else "fails: " + ", ".join(walk["failed"])
        checked = {"airborne_share": walk["airborne_share"], "walk_check": verdict}
    return {
        "label": e.label,
        "kind": e.kind,
        "mass_kg": e.mass_kg,
        "stage": e.stage,
        "generation": e.generation,
        "source": e.source,
        "metrics": {**r.metrics, **checked, **logged},
        "logged": e.logged,
    }


def reproduction_notes(results: Sequence[GaitResult]) -> list[str]:
    """Where a re-simulated gait's metrics differ from those its run logged."""
    notes = []
    for r in results:
        logged = r.entry.logged
        if not logged or logged.get("trials"):
            continue  # robust runs log aggregates over K variants, not the nominal robot
        diffs = [
            f"{k} {r.metrics[k]:.4f} vs logged {logged[k]:.4f}"
            for k in ("distance_m", "abs_m", "fitness")
            if isinstance(logged.get(k), float)
            and isinstance(r.metrics.get(k), float)
            and abs(r.metrics[k] - logged[k]) > REPRODUCE_TOL * max(1.0, abs(logged[k]))
        ]
        if diffs:
            notes.append(f"{r.entry.label}: re-simulated {', '.join(diffs)}")
    return notes


def path_series(results: Sequence[GaitResult]) -> list[plots.PathSeries]:
    """P over the valid samples of each result, originals dashed grey, evolved in colour."""
    styles = plots.series_styles([r.entry.kind for r in results])
    return [
        plots.PathSeries(
            r.entry.label,
            r.traj.time_s[r.valid],
            r.traj.p_pos[r.valid],
            r.fall_index is not None,
            float(r.traj.period_s),
            style,
        )
        for r, style in zip(results, styles, strict=True)
    ]


def bar_values(pairs: Sequence[tuple[GaitResult, GaitResult]]) -> dict[str, list]:
    """plot_bars input: (distance, ABS, fell) of each (original, evolved) pair."""

    def v(r: GaitResult) -> tuple:
        return (r.metrics["distance_m"], r.metrics["abs_m"], bool(r.metrics["fell"]))

    return {"original": [v(o) for o, _ in pairs], "evolved": [v(e) for _, e in pairs]}


class Page:
    """Collects figures and sections, then writes index.html."""

    def __init__(self, out_dir: Path, title: str):
        self.out = out_dir
        self.title = title
        self.parts: list[str] = []
        self.figures: dict[str, object] = {}
        self.files: list[Path] = []

    def text(self, markup: str) -> None:
        self.parts.append(markup)

    def figure(self, stem: str, fig, caption: str) -> None:
        self.files += plots.save_figure(fig, self.out, stem)
        self.figures[stem] = fig
        self.parts.append(
            f'<figure><a href="{stem}.svg"><img src="{stem}.png" alt="{html.escape(caption)}">'
            f"</a><figcaption>{html.escape(caption)} "
            f'(<a href="{stem}.png">PNG</a>, <a href="{stem}.svg">SVG</a>)</figcaption></figure>'
        )

    def table(self, rows: Sequence[dict], caption: str) -> None:
        head = "".join(f"<th>{html.escape(h)}</th>" for _, h, _ in TABLE_COLUMNS)
        body = []
        for row in rows:
            cells = "".join(
                f'<td data-key="{k}">{html.escape(format_cell(k, row["metrics"]))}</td>'
                for k, _, _ in TABLE_COLUMNS
            )
            cls = "original" if row["kind"] == "original" else "evolved"
            body.append(
                f'<tr class="{cls}"><th scope="row">{html.escape(row["label"])}</th>{cells}</tr>'
            )
        self.parts.append(
            f"<table><caption>{html.escape(caption)}</caption>"
            f"<thead><tr><th>gait</th>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
        )

    def write(self) -> Path:
        path = self.out / "index.html"
        text = HTML_TEMPLATE.format(title=html.escape(self.title), body="\n".join(self.parts))
        atomic_write_text(self.out / ICON_NAME, ICON_SVG)
        self.files.append(self.out / ICON_NAME)
        atomic_write_text(path, text)
        return path

    def finish(self, data: dict, table: list, started: float) -> dict:
        """Write data.json and index.html; the summary both report kinds return."""
        atomic_write_text(self.out / "data.json", json.dumps(data, indent=1, allow_nan=False))
        return {
            "index": self.write(),
            "out_dir": self.out,
            "table": table,
            "figures": self.figures,
            "files": self.files,
            "seconds": time.monotonic() - started,
        }


# The page's icon, a file in its folder (without one a browser asks an HTTP server for
# /favicon.ico, outside the folder: a 404 and a console error on every view).
ICON_NAME = "favicon.svg"
ICON_SVG = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16">'
    '<rect x="4" y="1" width="8" height="7" rx="1.5" fill="#1f4e79"/>'
    '<path d="M6 8v7M10 8v7" stroke="#1f4e79" stroke-width="2"/></svg>\n'
)

HTML_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<link rel="icon" type="image/svg+xml" href="favicon.svg">
<style>
body {{ font-family: system-ui, sans-serif; max-width: 1200px; margin: 1.5em auto;
  padding: 0 1em; color: #222; line-height: 1.45; }}
h1 {{ font-size: 1.6em; }} h2 {{ margin-top: 1.6em; border-bottom: 1px solid #ccc; }}
figure {{ margin: 1em 0; }} figure img, video {{ max-width: 100%; height: auto; }}
figcaption {{ color: #555; font-size: 0.92em; }}
table {{ border-collapse: collapse; font-size: 0.92em; margin: 1em 0; }}
caption {{ text-align: left; color: #555; padding-bottom: 0.3em; }}
th, td {{ border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }}
th[scope=row] {{ text-align: left; font-weight: normal; }}
tr.original {{ background: #f3f3f3; }} tr.evolved th[scope=row] {{ font-weight: 600; }}
code {{ background: #f3f3f3; padding: 0 0.2em; }}
</style></head>
<body>
{body}
</body></html>
"""


# Every file name a report writes (figure stems get .png and .svg).
FIGURE_STEMS = (
    "gait",
    "gait_stages",
    "fitness",
    "progress",
    "distance",
    "y_displacement",
    "z_displacement",
    "path",
    "distance_abs",
    "robustness",
    "pareto",
    "repertoire",
    "qd_progress",
)
_GAIT_COPIES = ("best.json", "best_stage*.json", "stage*_best_so_far_gen*.json")


def is_report_folder(out: Path) -> bool:
    """Whether ``out`` holds a report that evogait wrote (its index.html and data.json)."""
    try:
        data = json.loads((out / "data.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (out / "index.html").is_file() and isinstance(data, dict) and "table" in data


def prepare_dir(out: Path, force: bool = False, report_of: Path | None = None) -> None:
    """Create ``out``; remove what an earlier report wrote there (and nothing else).

    The folder follows the one output rule (evogait.outputs): never a run directory,
    never in its tree, but for the own report folder of ``report_of`` (the run that
    ``report`` reports on). Files of the report's names that are not an earlier report
    (index.html and data.json of one) are refused without ``force``; other files are
    left alone.
    """
    check_output(out, folder=True, report_of=report_of)
    stale = [out / f"{s}.{ext}" for s in FIGURE_STEMS for ext in ("png", "svg")]
    stale += [out / n for n in ("video.mp4", "index.html", "data.json", ICON_NAME)]
    stale += [p for pattern in _GAIT_COPIES for p in (out / "gaits").glob(pattern)]
    clashes = [p.name for p in stale if p.exists()]
    if clashes and not force and not is_report_folder(out):
        raise OutputExistsError(
            f"{out} holds {', '.join(clashes[:3])}{' ...' if len(clashes) > 3 else ''}, not "
            "an evogait report; pass `force` to replace them"
        )
    out.mkdir(parents=True, exist_ok=True)
    for p in stale:
        p.unlink(missing_ok=True)
