"""Read a run directory (finished, running or crashed) and re-simulate its gaits.

Everything here works from the files alone: ``config.json``, ``metrics.jsonl``,
``best_stage<k>.json`` / ``best.json`` and, for a stage still in progress, the latest
checkpoint. Re-simulating a gait with the run's own scenario reproduces the rollout the
run evaluated exactly (evaluation is deterministic), so the numbers shown are the
numbers the run saw.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evogait.errors import InputError
from evogait.evolve.config import RunConfig
from evogait.gait import BUILTIN_GAITS, Gait, GaitFileError, gait_from_dict, load_gait
from evogait.gait.file import read_gait_document
from evogait.robot.params import RobotParams
from evogait.sim.trajectory import Trajectory

_STAGE_FILE = re.compile(r"^best_stage(\d+)\.json$")


class RunReadError(InputError, ValueError):
    """A run directory or gait that cannot be read; the message is one line."""


@dataclass(frozen=True)
class GaitEntry:
    """One gait to show, and the robot it is shown on."""

    label: str
    """Legend / table label, e.g. 'original, 1.70 kg' or 'stage 2 best, 1.30 kg'."""
    kind: str
    """'original' or 'evolved'."""
    gait: Gait
    mass_kg: float
    """Robot mass it is simulated with in kg."""
    stage: int | None = None
    """1-based stage of an evolved gait (None for the original)."""
    generation: int | None = None
    """Generation (within its stage) it was found in."""
    source: str = ""
    """Where it came from: a file name in the run directory, 'built-in', or a checkpoint."""
    logged: dict | None = None
    """The metrics the run logged for it (gait-file meta or checkpoint), if any."""


@dataclass(frozen=True)
class RunData:
    """What a run directory holds, read without running anything."""

    run_dir: Path
    config: RunConfig
    rows: list[dict]
    """metrics.jsonl, one dict per generation, in order (unreadable lines skipped)."""
    original: Gait
    """The run's start gait (the thesis' original gait unless init.gait names another)."""
    bests: list[GaitEntry]
    """Best gait of every finished stage, then the best so far of an unfinished stage."""
    num_generations: int
    """Generations the config asks for, all stages together."""
    notes: list[str] = field(default_factory=list)
    """Anything odd found while reading (skipped log lines, corrupt checkpoint)."""

    @property
    def finished(self) -> bool:
        return len(self.rows) >= self.num_generations and (self.run_dir / "best.json").is_file()

    @property
    def final(self) -> GaitEntry | None:
        """The run's result: best.json, else the newest stage best or best so far."""
        return self.bests[-1] if self.bests else None

    @property
    def label(self) -> str:
        return self.config.name

    def status(self) -> str:
        """One line: finished, or how far an unfinished (running or crashed) run got."""
        done, total = len(self.rows), self.num_generations
        if self.finished:
            return f"finished: {done} of {total} generations"
        if done == 0:
            return f"not started: 0 of {total} generations logged"
        last = self.rows[-1]
        return (
            f"unfinished (running or stopped): {done} of {total} generations logged, "
            f"last: stage {last['stage']} generation {last['generation']}"
        )


def original_entry(run: RunData, mass_kg: float) -> GaitEntry:
    """The run's start gait on a robot of ``mass_kg`` (labelled 'original' for the
    thesis' gait, else by its name: e.g. 'start gait ready' for a search from standing)."""
    start = run.config.search.init.gait
    name = "original" if start == "original" else f"start gait {Path(start).name}"
    return GaitEntry(
        f"{name}, {mass_kg:.2f} kg",
        "original",
        run.original,
        mass_kg,
        None,
        None,
        run.config.search.init.gait,
    )


def load_run(
    run_dir: str | Path,
    *,
    allow_pickle: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> RunData:
    """Read a run directory.

    Args:
      run_dir: directory made by ``evogait evolve``.
      allow_pickle: also read a legacy pickle checkpoint (trusted run directories only).
      warn_fn: told (one line each, as ``evogait resume`` prints them) of each damaged
        newer checkpoint passed over for an older one; every such line is also one of
        the RunData's notes.

    Returns:
      RunData. Raises RunReadError (one line) if it is not a readable run directory.
    """
    from evogait.evolve.rundir import RunDirError, read_config

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunReadError(f"{run_dir}: no such run directory")
    try:
        cfg, sha = read_config(run_dir)
    except RunDirError as exc:
        raise RunReadError(str(exc)) from None
    notes: list[str] = []
    rows = _read_rows(run_dir / "metrics.jsonl", notes)
    from evogait.evolve.problem import start_gait

    try:
        template = start_gait(cfg)
    except GaitFileError as exc:
        raise RunReadError(f"{run_dir}: start gait: {exc}") from None
    bests = _stage_bests(run_dir, cfg, notes)
    current = _current_best(run_dir, cfg, sha, template, len(bests), notes, allow_pickle, warn_fn)
    if current is not None:
        bests.append(current)
    total = sum(st.generations for st in cfg.stages)
    if rows and all(r.get("best_fitness") is None for r in rows):
        notes.append(
            f"no candidate was stable: every one of the {len(rows)} logged generations "
            "has no best fitness (all unstable physics), so the best gaits shown are "
            "no better than any other"
        )
    return RunData(run_dir, cfg, rows, template, bests, total, notes)


def _read_rows(path: Path, notes: list[str]) -> list[dict]:
    """The log's rows in generation order (``rundir.read_rows``); skipped lines noted."""
    from evogait.evolve.rundir import read_rows

    if not path.is_file():
        return []
    rows, num_bad = read_rows(path.read_bytes())
    if num_bad:
        notes.append(f"metrics.jsonl: skipped {num_bad} unreadable line(s)")
    return rows


def _stage_bests(run_dir: Path, cfg: RunConfig, notes: list[str]) -> list[GaitEntry]:
    found = sorted(
        (int(m.group(1)), p) for p in run_dir.iterdir() if (m := _STAGE_FILE.match(p.name))
    )
    out: list[GaitEntry] = []
    for k, path in found:
        if k != len(out) + 1 or k > len(cfg.stages):
            notes.append(f"{path.name}: ignored (stages must be 1, 2, ... in order)")
            break
        try:  # read once, through the one bounded reader, and validated
            document = read_gait_document(path)
            gait = gait_from_dict(document, source=str(path))
        except GaitFileError as exc:
            notes.append(f"{path.name}: unreadable ({str(exc)[:120]})")
            break
        meta = document.get("meta") or {}
        mass = float(meta.get("mass_kg", cfg.stages[k - 1].mass_kg))
        out.append(
            GaitEntry(
                f"stage {k} best, {mass:.2f} kg",
                "evolved",
                gait,
                mass,
                k,
                meta.get("generation"),
                path.name,
                meta.get("metrics"),
            )
        )
    return out


def _current_best(
    run_dir: Path,
    cfg: RunConfig,
    config_sha256: str,
    template: Gait,
    num_done: int,
    notes: list[str],
    allow_pickle: bool = False,
    warn_fn: Callable[[str], None] | None = None,
) -> GaitEntry | None:
    """Best individual of the newest intact checkpoint, if its stage is unfinished.

    Raises RunReadError for a checkpoint the run did not reach (``restore``)."""
    from evogait.evolve.checkpoint import CheckpointError, latest_intact
    from evogait.evolve.problem import make_run_problem
    from evogait.evolve.restore import check_checkpoint

    def note(line: str) -> None:
        notes.append(line)
        if warn_fn is not None:
            warn_fn(line)

    try:
        found = latest_intact(run_dir, config_sha256, allow_pickle=allow_pickle, warn_fn=note)
    except CheckpointError as exc:
        notes.append(str(exc))
        return None
    if found is None:
        return None
    latest, state = found
    try:  # a checkpoint the run reached, every array checked (as resume checks it)
        check_checkpoint(state, cfg, template, str(latest))
    except CheckpointError as exc:
        raise RunReadError(str(exc)) from None
    stage = int(state["stage"])  # 0-based
    if stage < num_done:
        return None  # its stage's best is already in best_stage<k>.json
    fit = np.asarray(state["fitness"], dtype=float)
    mass = cfg.stages[stage].mass_kg
    gen = int(state["generation"])
    start = state.get("start")  # search.keep_start: the stage's start gait, if it leads
    start_fit = start.get("fitness") if isinstance(start, dict) else None
    top = float(np.max(np.where(np.isfinite(fit), fit, -np.inf)))
    if isinstance(start_fit, float) and start_fit > top:
        try:
            gait = template if stage == 0 else load_gait(run_dir / f"best_stage{stage}.json")
        except GaitFileError as exc:
            notes.append(f"start gait of stage {stage + 1}: unreadable ({str(exc)[:120]})")
            return None
        return GaitEntry(
            f"stage {stage + 1} best so far: its start gait (gen {gen}), {mass:.2f} kg",
            "evolved", gait, mass, stage + 1, gen, f"checkpoints/{latest.name}",
            start.get("metrics"),
        )  # fmt: skip
    if not np.isfinite(fit).any():
        return None
    i = int(np.argmax(np.where(np.isfinite(fit), fit, -np.inf)))
    problem = make_run_problem(cfg, template)
    return GaitEntry(
        f"stage {stage + 1} best so far (gen {gen}), {mass:.2f} kg",
        "evolved",
        problem.decode(state["population"][i]),
        mass,
        stage + 1,
        gen,
        f"checkpoints/{latest.name}",
        state["metrics"][i],
    )


@dataclass(frozen=True)
class GaitResult:
    """A gait entry with its re-simulated trajectory and metrics."""

    entry: GaitEntry
    traj: Trajectory
    metrics: dict
    """``score.score`` of the rollout: metrics, cycle_continuity_rad, fitness (the run's
    weights) and sim_steps."""
    fall_index: int | None
    """Sample index of the fall, or None."""
    z_fall_m: float
    """Fall height of P for this mass in m."""
    robot: RobotParams | None = None
    """The robot it was simulated with (``build_model(robot)`` is its model)."""

    @property
    def valid(self) -> slice:
        """Samples the metrics use: up to and including the fall."""
        n = self.traj.num_samples
        return slice(0, n if self.fall_index is None else self.fall_index + 1)


def no_sample_notes(results: Sequence[GaitResult]) -> list[str]:
    """A note for each gait whose rollout went unstable before its first sample: its
    lines in the figures are empty and it has no video clip."""
    return [
        f"{r.entry.label}: {r.metrics.get('error') or 'unstable physics'} before the "
        "first sample, so its trajectory is empty: its figure lines are empty and it has "
        "no video clip"
        for r in results
        if r.traj.num_samples == 0
    ]


def simulate_entries(
    entries: Sequence[GaitEntry], config: RunConfig, num_threads: int | None = None
) -> list[GaitResult]:
    """Re-simulate gaits exactly as the run evaluated them (its robot, cycles, dt, servo
    speed).

    Args:
      entries: gaits with their masses.
      config: the run's config (scenario and fitness weights).
      num_threads: simulation threads (None = one per core).

    Returns:
      One GaitResult per entry, in order.
    """
    from evogait.evolve.problem import run_eval_spec
    from evogait.metrics import fall_index
    from evogait.score import simulate_and_score
    from evogait.sim.rollout import Simulator

    # The run's own evaluation task, with the gaits given as they are (no decoding).
    spec = run_eval_spec(config)
    out: list[GaitResult | None] = [None] * len(entries)
    by_mass: dict[float, list[int]] = {}
    for i, e in enumerate(entries):
        by_mass.setdefault(float(e.mass_kg), []).append(i)
    with Simulator(num_threads) as sim:
        for mass, idx in by_mass.items():
            sc = spec.scenario(mass)
            gaits: list[Any] = [entries[i].gait for i in idx]
            scored = simulate_and_score(sim, gaits, sc, spec.fitness, spec.num_timestamps)
            for i, r in zip(idx, scored, strict=True):
                out[i] = GaitResult(
                    entries[i], r.traj, r.metrics, fall_index(r.traj, r.z_fall_m), r.z_fall_m,
                    sc.robot,
                )  # fmt: skip
    return [r for r in out if r is not None]


def load_gait_spec(spec: str) -> tuple[Gait, float | None]:
    """A gait by built-in name or file, and the mass its file's meta names (if any).

    Raises RunReadError (one line) for a bad name or file.
    """
    path = Path(spec)
    document = None
    try:
        if spec in BUILTIN_GAITS or not path.is_file():
            gait = load_gait(spec)  # a built-in, or the one-line "no such gait file"
        else:  # read once, through the one bounded reader, and validated
            document = read_gait_document(path)
            gait = gait_from_dict(document, source=str(path))
    except GaitFileError as exc:
        raise RunReadError(str(exc)) from None
    mass = None
    meta = (document.get("meta") or {}) if isinstance(document, dict) else {}
    try:
        mass = float(meta["mass_kg"]) if "mass_kg" in meta else None
    except (ValueError, TypeError):
        mass = None
    return gait, mass
