"""Command ``front``: the Pareto front of an NSGA-II run, as a table, a gait file or a figure.

The table goes to stdout; a written file's path too. Bad input (a run of another
strategy, a member number out of range, a missing directory) is one line on stderr and
status 2, as every command's.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from evogait.cli.common import COUNT, allow_pickle_option, warn
from evogait.errors import InputError
from evogait.outputs import check_output


def _cell(value: float | None) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.4g}"


def front_table(doc: dict) -> list[str]:
    """The table's lines: member, each objective (with its unit), dx (unless an
    objective already) and fell."""
    names = [o["name"] for o in doc["objectives"]]
    extra_dx = "dx" not in names
    head = ["member", *(o["label"] for o in doc["objectives"])]
    head += ["dx (m)"] * extra_dx + ["fell"]
    rows = []
    for m in doc["members"]:
        metrics = m["metrics"] or {}
        row = [str(m["member"]), *(_cell(m["objectives"][n]) for n in names)]
        row += [_cell(metrics.get("dx_m"))] * extra_dx
        rows.append(row + ["yes" if metrics.get("fell") else "no"])
    widths = [max(len(r[c]) for r in [head, *rows]) for c in range(len(head))]
    return ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *rows]]


@click.command("front")
@click.argument("run_dir")
@click.option(
    "--export", "member", type=COUNT, default=None, help="Front member K to write as a gait file."
)
@click.option("--out", "out_path", default=None, help="Gait file (.json) that --export writes.")
@click.option(
    "--plot", "plot_path", default=None, help="Write the front's figure (.png/.svg/.pdf)."
)
@click.option("--force", is_flag=True, help="Replace an existing --out or --plot file.")
@allow_pickle_option
def front(
    run_dir: str, member: int | None, out_path: str | None, plot_path: str | None,
    force: bool, allow_pickle: bool,
) -> None:  # fmt: skip
    """Show the first Pareto front of an NSGA-II run (its newest checkpoint)."""
    from evogait.evolve.nsga2 import load_front

    if (member is None) != (out_path is None):
        raise InputError("give --export K and --out FILE.json together")
    if out_path is not None and Path(out_path).suffix.lower() != ".json":
        raise InputError(f"--out must name a .json gait file, got {out_path}")
    for path in filter(None, (out_path, plot_path)):
        check_output(path, force=force)  # never a run directory's own files
    if plot_path is not None and Path(plot_path).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"--plot must end in .png, .svg or .pdf, got {plot_path}")
    doc = load_front(run_dir, allow_pickle=allow_pickle, warn_fn=warn)
    members = doc["members"]
    if member is not None and not 1 <= member <= len(members):
        raise InputError(
            f"--export: member {member} is not on the front (members 1..{len(members)})"
        )
    click.echo(
        f"stage {doc['stage']} ({doc['mass_kg']:.2f} kg), generation {doc['generation']} "
        f"({doc['checkpoint']}): {len(members)} of {len(doc['population']['rank'])} on "
        "the first front"
    )
    for line in front_table(doc):
        click.echo(line)
    if member is not None and out_path is not None:
        from evogait.gait import gait_from_dict, save_gait

        chosen = members[member - 1]["gait"]
        gait = gait_from_dict(chosen, source=f"front member {member}")
        click.echo(str(save_gait(gait, out_path, name=chosen.get("name"), meta=chosen["meta"])))
    if plot_path is not None:
        from evogait.viz import deps

        deps.require(*deps.PLOT_MODULES)
        from evogait.viz.pareto import plot_front
        from evogait.viz.plots import write_figure

        click.echo(str(write_figure(plot_front(doc, run_dir), plot_path)))


COMMANDS = (front,)
