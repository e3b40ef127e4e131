"""Command ``repertoire``: a repertoire run's archive as a table, a heat map or a gait file.

The table (or ``--json``) goes to stdout, a written file's path too. A cell is chosen by
its grid coordinates (``--cell i,j``) or by the behaviour wanted (``--speed``,
``--turn``, ``--lateral``: the filled cell nearest it). Bad input (a run of another
strategy, no checkpoint, an empty archive or cell, a cell outside the grid, a descriptor
the grid lacks) is one line on stderr and status 2, as every command's.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from evogait.cli.common import Number, allow_pickle_option, warn
from evogait.errors import InputError
from evogait.outputs import check_output

FLAGS = {"forward_speed": "--speed", "turn_rate": "--turn", "lateral_speed": "--lateral"}
"""Descriptor -> the flag that asks for it."""
MAX_COORD = 999
"""Largest cell coordinate (an axis has at most 1000 cells)."""


class CellType(click.ParamType):
    """Grid coordinates 'i,j[,k]': one to three whole numbers 0..MAX_COORD."""

    name = "I,J[,K]"
    _part = Number(int, 0, MAX_COORD)

    def convert(self, value, param, ctx):  # noqa: ANN001, ANN201 - click's signature
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        if not 1 <= len(parts) <= 3:
            self.fail(f"{str(value)[:40]!r} is not i,j[,k] (1 to 3 coordinates)", param, ctx)
        return tuple(self._part.convert(p, param, ctx) for p in parts)


def _cell(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{value:.4g}"


def archive_table(archive) -> list[str]:  # noqa: ANN001 - a viz.repertoire.Archive
    """The table's lines: cell coordinates, each axis' cell range, the measured
    descriptors, objective, survival, power and the generation found, sorted by the
    descriptors (first axis' cell, then the second's, ...)."""
    from evogait.viz.repertoire import cell_text

    head = ["cell"] + [f"{a.name} cell ({a.unit})" for a in archive.axes]
    head += [f"{a.name} ({a.unit})" for a in archive.axes]
    head += ["objective", "survival", "power (W)", "found"]
    coords = archive.coords
    rows = []
    for k in range(archive.num_filled):  # ascending grid index: row-major over the axes
        row = [cell_text(coords[k])]
        row += [a.range_text(int(c)) for a, c in zip(archive.axes, coords[k], strict=True)]
        row += [_cell(float(v)) for v in archive.measures[k]]
        row += [_cell(float(archive.objective[k])), _cell(float(archive.survival[k]))]
        row += [_cell(float(archive.power_w[k])), str(int(archive.found[k]))]
        rows.append(row)
    widths = [max(len(r[c]) for r in [head, *rows]) for c in range(len(head))]
    return ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *rows]]


def _requested(archive, wanted: dict[str, float | None]) -> dict[str, float]:  # noqa: ANN001
    """The behaviour asked for by flag, refused (one line) where it does not fit the grid."""
    names = [a.name for a in archive.axes]
    given = {d: v for d, v in wanted.items() if v is not None}
    for d in given:
        if d not in names:
            raise InputError(
                f"{FLAGS[d]}: this run's grid has no {d} axis (its axes: {', '.join(names)})"
            )
    missing = [FLAGS[n] for n in names if n not in given]
    if missing:
        flags = " ".join(FLAGS[n] for n in names)
        raise InputError(
            f"give {flags} (one value per axis of this run's grid); missing {', '.join(missing)}"
        )
    return given


@click.command("repertoire")
@click.argument("run_dir")
@click.option("--json", "as_json", is_flag=True, help="Print the archive as one JSON object.")
@click.option(
    "--plot", "plot_path", default=None, metavar="FILE",
    help="Write the heat map of the grid (.png/.svg/.pdf).",
)  # fmt: skip
@click.option(
    "--export", "export_path", default=None, metavar="FILE.json",
    help="Gait file (.json) to write the chosen cell's gait to (--cell or --speed/--turn).",
)  # fmt: skip
@click.option(
    "--cell", "cell", type=CellType(), default=None,
    help="The cell to export by grid coordinates i,j[,k] (as the table lists them).",
)  # fmt: skip
@click.option(
    "--speed", type=Number(float, -10.0, 10.0), default=None,
    help="Export the filled cell nearest this forward speed (m/s) ...",
)  # fmt: skip
@click.option(
    "--turn", type=Number(float, -1000.0, 1000.0), default=None,
    help="... this turn rate (deg/s, + left) ...",
)  # fmt: skip
@click.option(
    "--lateral", type=Number(float, -10.0, 10.0), default=None,
    help="... and this lateral speed (m/s, + left), for the axes the grid has (distance "
    "over each axis' range).",
)  # fmt: skip
@click.option("--force", is_flag=True, help="Replace an existing --export or --plot file.")
@allow_pickle_option
def repertoire(
    run_dir: str, as_json: bool, plot_path: str | None, export_path: str | None,
    cell: tuple[int, ...] | None, speed: float | None, turn: float | None,
    lateral: float | None, force: bool, allow_pickle: bool,
) -> None:  # fmt: skip
    """Show the archive of a repertoire run (its newest checkpoint): every filled cell."""
    from evogait.viz import repertoire as rep

    wanted = {"forward_speed": speed, "turn_rate": turn, "lateral_speed": lateral}
    by_behaviour = any(v is not None for v in wanted.values())
    if cell is not None and by_behaviour:
        raise InputError("give either --cell or --speed/--turn/--lateral, not both")
    if export_path is None and (cell is not None or by_behaviour):
        what = "--cell" if cell is not None else "--speed/--turn/--lateral"
        raise InputError(f"{what} chooses the cell to export: give --export FILE.json too")
    if export_path is not None and cell is None and not by_behaviour:
        raise InputError("--export needs the cell: --cell i,j or --speed V --turn W")
    if export_path is not None and Path(export_path).suffix.lower() != ".json":
        raise InputError(f"--export must name a .json gait file, got {export_path}")
    if plot_path is not None and Path(plot_path).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"--plot must end in .png, .svg or .pdf, got {plot_path}")
    for path in filter(None, (export_path, plot_path)):
        check_output(path, force=force)  # never a run directory's own files
    if plot_path is not None:
        from evogait.viz import deps

        deps.require(*deps.PLOT_MODULES)

    archive = rep.load_archive(run_dir, allow_pickle=allow_pickle, warn_fn=warn)
    rep.require_filled(archive)
    chosen, requested, distance = None, None, None
    if cell is not None:
        chosen = rep.find_cell(archive, cell)
    elif by_behaviour:
        requested = _requested(archive, wanted)
        chosen, distance = rep.nearest_cell(archive, requested)

    written: dict[str, str] = {}
    if chosen is not None and export_path is not None:
        written["export"] = str(rep.export_cell(archive, chosen, export_path, requested))
    if plot_path is not None:
        from evogait.viz.plots import write_figure

        written["plot"] = str(write_figure(rep.plot_archive(archive), plot_path))
    if as_json:
        doc = archive.document()
        if chosen is not None:
            doc["exported"] = {**archive.row(chosen), "path": written["export"]}
            if requested is not None:
                doc["exported"]["distance"] = distance
        if "plot" in written:
            doc["plot"] = written["plot"]
        click.echo(json.dumps(doc, allow_nan=False))
        return
    click.echo(archive.header())
    for line in archive_table(archive):
        click.echo(line)
    if chosen is not None:
        how = ""
        if requested is not None:
            asked = ", ".join(f"{n} {v:g}" for n, v in requested.items())
            how = f" (nearest to {asked}: {distance:.3g} range widths away)"
        click.echo(f"cell {rep.cell_text(archive.coords[chosen])}{how} -> {written['export']}")
    if "plot" in written:
        click.echo(written["plot"])


COMMANDS = (repertoire,)
