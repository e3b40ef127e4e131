"""``evogait identify --per-servo``: every servo fitted from its calibration recording."""

from __future__ import annotations

from pathlib import Path

import click

from evogait.errors import InputError

MAX_FILES = 253


def recording_paths(items: tuple[str, ...]) -> list[Path]:
    """The recordings named: files as given, a folder as its servo_*.json (sorted)."""
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            found = sorted(p.glob("servo_*.json"))
            if not found:
                raise InputError(
                    f"{p}: no servo_*.json recordings (`evogait calibrate` writes them)"
                )
            out += found
        else:
            out.append(p)
    if len(out) > MAX_FILES:
        raise InputError(f"{len(out)} recordings; at most {MAX_FILES} servos")
    return out


def fit_table(fit) -> str:  # noqa: ANN001 -- a PerServoFit
    """One row per servo: each value with its sd, errors before -> after."""
    rows = [
        f"{'servo':>5} {'dead time ms':>14} {'stiffness':>13} {'dead band':>12} "
        f"{'punch':>12} {'zero ticks':>12}  error ticks RMS"
    ]
    for sid, f in sorted(fit.servos.items()):
        v, sd = f.values, f.sd
        cells = [
            f"{v['latency_s'] * 1e3:6.1f} ±{sd['latency_s'] * 1e3:4.1f}",
            f"{v['stiffness_scale']:5.2f} ±{sd['stiffness_scale']:4.2f}",
            f"{v['margin_ticks']:4.1f} ±{sd['margin_ticks']:4.1f}",
            f"{v['punch_scale']:4.2f} ±{sd['punch_scale']:4.2f}",
            f"{v['zero_offset_ticks']:+5.1f} ±{sd['zero_offset_ticks']:4.1f}",
        ]
        note = f"  (not shown: {', '.join(f.not_shown)})" if f.not_shown else ""
        rows.append(
            f"{sid:>5} {cells[0]:>14} {cells[1]:>13} {cells[2]:>12} {cells[3]:>12} "
            f"{cells[4]:>12}  {f.error_before:.2f} -> {f.error_after:.2f}{note}"
        )
    shared = ", ".join(
        f"{lab} {nom:.4g} -> {val:.4g}"
        for lab, nom, val in zip(
            fit.shared_labels, fit.shared_nominal, fit.shared_fitted, strict=True
        )
    )
    rows.append(f"shared: {shared}")
    rows.append(
        f"error {fit.error_before:.3f} -> {fit.error_after:.3f} ticks RMS over all servos "
        f"({fit.evaluations} replays of every recording)"
    )
    return "\n".join(rows)


def identify_servos(
    items: tuple[str, ...],
    out: str,
    force: bool,
    seed: int,
    max_evals: int,
    iterations: int | None = None,
) -> None:
    from evogait.cli.progress import identify_progress
    from evogait.identify.per_servo import check_servo_recordings, identify_per_servo
    from evogait.identify.replay import segments
    from evogait.identify.robotfile import per_servo_robot_file
    from evogait.outputs import check_output
    from evogait.recording import RecordingError, load_recording
    from evogait.robot.file import save_robot_file

    paths = recording_paths(items)
    check_output(out, force=force, inputs=[str(p) for p in paths])  # before any work
    recs = []
    for path in paths:
        rec = load_recording(path)
        try:
            segments(rec)
        except RecordingError as exc:
            raise RecordingError(f"{path}: {exc}") from None
        recs.append(rec)
    try:
        check_servo_recordings(recs)
    except InputError as exc:
        raise InputError(f"{exc}") from None
    budget = {} if iterations is None else {
        "lm_iterations": iterations, "joint_iterations": iterations
    }  # fmt: skip
    flags = f"--seed {seed} --max-evals {max_evals}"
    flags += "" if iterations is None else f" --iterations {iterations}"
    command = f"evogait identify --per-servo {' '.join(items)} {flags}"
    made_by = {"command": command[:4000], "recordings": [str(p) for p in paths]}
    with identify_progress(max_evals) as progress_fn:
        fit = identify_per_servo(
            recs, seed=seed, max_evals=max_evals, progress_fn=progress_fn, **budget
        )
    click.echo(fit_table(fit))
    click.echo(f"wrote {save_robot_file(per_servo_robot_file(fit, made_by), out)}")
