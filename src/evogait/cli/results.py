"""Commands ``report``, ``compare``, ``video``, ``plot`` and ``view``: figures of gaits and runs.

Progress goes to stderr; results (paths) to stdout.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from evogait.cli.common import Number, allow_pickle_option, cycles_option, mass_option, warn
from evogait.errors import InputError, SetupError
from evogait.outputs import check_output

_force_option = click.option(
    "--force", is_flag=True, help="Replace an existing output (never an input or a run's file)."
)


def _mass(mass: float | None) -> float | None:
    if mass is not None and not (math.isfinite(mass) and mass > 0):
        raise InputError(f"--mass must be a positive number of kg, got {mass}")
    return mass


def _cycles(cycles: int) -> int:
    if cycles < 1:
        raise InputError(f"--cycles must be at least 1, got {cycles}")
    return cycles


def _gait(spec: str):  # noqa: ANN202 - (Gait, mass_kg from the file or None)
    from evogait.viz.rundata import load_gait_spec

    return load_gait_spec(spec)


@click.command("report")
@click.argument("run_dir")
@click.option("--out", "out_dir", default=None, help="Report folder (default: RUN_DIR/report).")
@click.option("--no-video", is_flag=True, help="Skip the MP4 (the slow part without a GPU).")
@_force_option
@click.option(
    "--robustness",
    "robustness_trials",
    type=Number(int, 0, 1000),  # viz.robustness.MAX_REPORT_TRIALS (not imported)
    default=0,
    show_default=True,
    help="Add a Robustness section: survival and distance of the start gait and each "
    "stage's best over this many randomised trials (the run's [randomise] ranges and "
    "seed; 0: off).",
)
@allow_pickle_option
def report(
    run_dir: str,
    out_dir: str | None,
    no_video: bool,
    force: bool,
    robustness_trials: int,
    allow_pickle: bool,
) -> None:
    """Write an HTML report of a run: the thesis' chapter-5 figures, a table and a video."""
    from evogait.viz import deps, gl
    from evogait.viz.robustness import check_trials

    check_trials(robustness_trials)  # before minutes of work
    deps.require(*(deps.PLOT_MODULES if no_video else deps.VIDEO_MODULES))
    if not no_video:
        gl.select_backend()
    from evogait.cli.progress import task_progress
    from evogait.viz.report import build_report

    with task_progress() as progress_fn:
        res = build_report(
            run_dir,
            out_dir,
            progress_fn,
            video=not no_video,
            allow_pickle=allow_pickle,
            robustness_trials=robustness_trials,
            force=force,
            warn_fn=warn,
        )
    click.echo(f"report written in {res['seconds']:.0f} s", err=True)
    click.echo(str(res["index"]))


@click.command("compare")
@click.argument("run_dirs", nargs=-1, required=True)
@click.option("--out", "out_dir", default="comparison", show_default=True, help="Report folder.")
@_force_option
@allow_pickle_option
def compare(run_dirs: tuple[str, ...], out_dir: str, force: bool, allow_pickle: bool) -> None:
    """Compare several runs (e.g. the thesis' iterations) in one HTML report."""
    from evogait.viz import deps

    deps.require(*deps.PLOT_MODULES)
    from evogait.cli.progress import task_progress
    from evogait.viz.report import build_comparison

    with task_progress() as progress_fn:
        res = build_comparison(
            list(run_dirs), out_dir, progress_fn, allow_pickle=allow_pickle, force=force,
            warn_fn=warn,
        )  # fmt: skip
    click.echo(f"comparison written in {res['seconds']:.0f} s", err=True)
    click.echo(str(res["index"]))


_mass_option = mass_option("Robot mass in kg (default: the gait file's meta.mass_kg, else 0.58).")


@click.command("video")
@click.argument("gait_spec", metavar="GAIT")
@click.option("--out", "out_path", required=True, help="Output MP4 file.")
@_mass_option
@cycles_option()
@_force_option
def video(gait_spec: str, out_path: str, mass: float | None, cycles: int, force: bool) -> None:
    """Render a gait walking in the simulator to an MP4 (offscreen, camera follows)."""
    from evogait.viz import deps, gl

    mass, cycles = _mass(mass), _cycles(cycles)
    gait, file_mass = _gait(gait_spec)
    if Path(out_path).suffix.lower() != ".mp4":
        raise InputError(f"--out must name an .mp4 file, got {out_path}")
    check_output(out_path, force=force, inputs=[gait_spec])
    deps.require(*deps.VIDEO_MODULES)
    gl.select_backend()
    from evogait.cli.progress import task_progress
    from evogait.viz.video import render_gait_video

    m = mass or file_mass or 0.58
    with task_progress() as progress_fn:
        res = render_gait_video(gait, out_path, m, cycles, Path(gait_spec).stem, progress_fn)
    met = res["metrics"]
    fell = f", fell at {met['time_to_fall_s']:.2f} s" if met["fell"] else ""
    click.echo(
        f"{res['num_frames']} frames, {res['duration_s']:.1f} s at {m:.2f} kg: "
        f"distance {met['distance_m']:.3f} m{fell}",
        err=True,
    )
    click.echo(res["path"])


@click.command("plot")
@click.argument("gait_spec", metavar="GAIT")
@click.option(
    "--out",
    "out_path",
    default=None,
    help="Image file, .png/.svg/.pdf (default: <GAIT name>_gait.png).",
)
@_force_option
def plot(gait_spec: str, out_path: str | None, force: bool) -> None:
    """Draw a gait's plot: each motor's servo angle over one cycle."""
    from evogait.viz import deps

    gait, _ = _gait(gait_spec)
    path = Path(out_path or f"{Path(gait_spec).stem}_gait.png")
    if path.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"--out must end in .png, .svg or .pdf, got {path}")
    check_output(path, force=force, inputs=[gait_spec])
    deps.require(*deps.PLOT_MODULES)
    from evogait.viz import plots

    plots.write_figure(plots.plot_gaits([(Path(gait_spec).stem, gait)]), path)
    click.echo(str(path))


@click.command("view")
@click.argument("gait_spec", metavar="GAIT")
@_mass_option
@cycles_option()
def view(gait_spec: str, mass: float | None, cycles: int) -> None:
    """Play a gait in the interactive MuJoCo viewer (needs a display), looping."""
    from evogait.viz import gl

    mass, cycles = _mass(mass), _cycles(cycles)
    gait, file_mass = _gait(gait_spec)
    if not gl.has_display():
        raise SetupError(
            "no display: DISPLAY and WAYLAND_DISPLAY are unset; "
            "render a video instead with 'evogait video GAIT --out FILE.mp4'"
        )
    from evogait.viz.viewer import view_gait

    view_gait(gait, mass or file_mass or 0.58, cycles, lambda line: click.echo(line, err=True))


COMMANDS = (report, compare, video, plot, view)
