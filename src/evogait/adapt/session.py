"""An adaptation's folder (OUT): what it holds, how it is made, resumed and finished.

``adapt(out, settings)`` is the whole of ``evogait adapt``. OUT holds

    adapt.json        the manifest: the settings, the command, the robot file's text, and
                      per gait adapted (a job) its start, run config and budget
    start*.json       the start gaits that are not built-ins (copies: a resumed run reads
                      what the first one read)
    run/              the run directory of the search (``evolve.runner``)
    adapted.json      the adapted gait, as it plays (compensated where that is on)
    candidates/       the candidate set for the trials on the robot (``adapt.candidates``)

and with a steering set (``settings.set``) one folder per role with its run/,
adapted.json and candidates/, and ``set/`` (``set.toml`` and the six gaits), which
``evogait export --set OUT/set/set.toml`` takes. The manifest and the start copies are
written in one piece before any search, with the budget already turned into
generations (``search.plan_generations``), so a rerun of the same command after a kill
continues each run from its newest checkpoint (the evolve runner's resume) and ends
bit-identically. A rerun with other settings, of another robot file or gait, or an OUT
that holds anything else is refused (one line), and nothing is changed.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from evogait.adapt import results
from evogait.adapt.search import PROFILES, ROLE_DIRECTIONS, Budget, adapt_config, plan_generations
from evogait.errors import InputError
from evogait.gait import BUILTIN_GAITS, Gait, gait_to_dict, load_gait
from evogait.robot.file import RobotFile, dumps_robot_file, load_robot_file

FORMAT = "evogait-adapt"
FORMAT_VERSION = 1
MANIFEST = "adapt.json"
MAX_MINUTES = 600.0
"""Longest budget, minutes (ten hours)."""
MAX_MANIFEST_BYTES = 4_000_000

LineFn = Callable[[str], None]


class AdaptError(InputError, ValueError):
    """An adaptation that cannot be made or continued as asked; one line."""


@dataclass(frozen=True)
class AdaptSettings:
    """Everything that decides an adaptation's result (the workers do not)."""

    robot_file: str
    """The robot file (its text is compared on a rerun, not its path)."""
    gait: str | None = None
    """The start gait: a built-in name or a gait file (None with ``set``)."""
    set: str | None = None
    """A steering set (``steer.gaitset.load_set``) to adapt role by role."""
    mass_kg: float = 1.7
    minutes: float = 30.0
    """Budget on this machine, all gaits together."""
    generations: int | None = None
    """Exact generations per run instead of the minutes (tests, a repeat elsewhere)."""
    seed: int = 0
    compensate: bool = True
    """Search on the equalised robot and write the gait compensated (``deadtime``)."""
    direction: str | None = None
    """The start gait's direction of travel (a key of ``search.PROFILES``); None: a
    steering built-in's own (``search.ROLE_DIRECTIONS``), else forward. Not with ``set``."""
    population: int = 16
    trials: int = 6
    """K, the trials every member meets per generation."""
    duration_s: float = 10.0
    """Simulated time of each rollout: the trials on the robot are 10 s."""
    candidate_trials: int = 20
    """M, the residual trials every candidate is scored on."""

    def key(self) -> dict[str, Any]:
        """The settings a rerun must repeat (the robot file's path aside)."""
        return {k: v for k, v in asdict(self).items() if k != "robot_file"}


def check_settings(s: AdaptSettings) -> None:
    """Refuse (one line, naming the flag) settings no adaptation can have."""
    if (s.gait is None) == (s.set is None):
        raise AdaptError("give a GAIT to adapt, or a steering set with --set SET (not both)")
    if not 0 < s.minutes <= MAX_MINUTES:
        raise AdaptError(
            f"--minutes must be above 0 and at most {MAX_MINUTES:g}, got {s.minutes:g}"
        )
    if s.direction is not None and s.direction not in PROFILES:
        raise AdaptError(f"--direction must be one of {', '.join(PROFILES)}")
    if s.set is not None and s.direction is not None:
        raise AdaptError("--direction is the GAIT's; a set's roles have their own")


def resolved(s: AdaptSettings) -> AdaptSettings:
    """``s`` with GAIT's direction of travel decided: a steering built-in walks its role's
    way (a turn, which no fitness scores, needs --direction); anything else forward."""
    if s.set is not None or s.direction is not None:
        return s
    if s.gait in ROLE_DIRECTIONS:
        if ROLE_DIRECTIONS[s.gait] is None:
            raise AdaptError(
                f"{s.gait} turns, and no fitness scores a turn: give --direction to search "
                "it as a walk, or adapt it within --set (compensated only)"
            )
        return replace(s, direction=ROLE_DIRECTIONS[s.gait])
    return replace(s, direction="forward")


@dataclass(frozen=True)
class Start:
    """One gait to adapt: its role in a set (None for GAIT), its gait and where from."""

    role: str | None
    source: str
    """As the user named it (GAIT, or the set's source of the role)."""
    gait: Gait
    builtin: str | None
    """The built-in's name, when it is one (no copy is written)."""

    @property
    def folder(self) -> str:
        return self.role or ""

    @property
    def copy_name(self) -> str:
        return f"start-{self.role}.json" if self.role else "start.json"


def _builtin_of(text: str) -> str | None:
    name = text.removeprefix("built-in ")
    return name if name in BUILTIN_GAITS else None


def starts_of(s: AdaptSettings) -> list[Start]:
    """The gaits ``s`` adapts, with what they are read from."""
    if s.gait is not None:
        gait = load_gait(s.gait)
        return [Start(None, s.gait, gait, s.gait if s.gait in BUILTIN_GAITS else None)]
    from evogait.steer import load_set

    gaits = load_set(s.set)
    return [
        Start(role, gaits.sources[role], gaits[role], _builtin_of(gaits.sources[role]))
        for role in gaits
    ]


def _doc_key(gait: Gait) -> str:
    doc = gait_to_dict(gait)
    return json.dumps([doc["period_s"], doc["motor_ids"], doc["params"], doc["hold"]])


def _copy_text(start: Start) -> str:
    if start.role is None and start.builtin is None:
        return Path(start.source).read_bytes().decode("utf-8")  # the file read, as it is
    return json.dumps(gait_to_dict(start.gait, name=start.role), indent=1) + "\n"


def _ref(out: Path, start: Start) -> str:
    """How the run config names the start: the built-in, else the copy's absolute path."""
    return start.builtin or str((out / start.copy_name).absolute())


# ------------------------------------------------------------------ the OUT folder
def read_manifest(out: Path) -> dict | None:
    """OUT's manifest, None for an OUT that is new (missing or empty); AdaptError for an
    OUT that holds anything else."""
    if not out.exists():
        return None
    if not out.is_dir():
        raise AdaptError(f"{out} exists and is not a folder; give another --out")
    path = out / MANIFEST
    if not path.is_file():
        # Hidden entries aside (a killed atomic write's staging folder): never written over.
        if any(not p.name.startswith(".") for p in out.iterdir()):
            raise AdaptError(
                f"{out} holds other files and no {MANIFEST}: not an adaptation; "
                "give an empty or new --out"
            )
        return None
    from evogait.userfile import load_document

    doc = load_document(path, "adaptation manifest", MAX_MANIFEST_BYTES, AdaptError)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise AdaptError(f"{path}: not an evogait adaptation manifest")
    if doc.get("format_version") != FORMAT_VERSION:
        raise AdaptError(f"{path}: format_version must be {FORMAT_VERSION}")
    return doc


def _check_same(out: Path, doc: dict, s: AdaptSettings, rf: RobotFile, starts: list[Start]):
    here, there = s.key(), doc.get("settings", {})
    for key, value in here.items():
        if there.get(key) != value:
            raise AdaptError(
                f"{out} holds an adaptation with other settings ({key}: {there.get(key)!r} "
                f"there, {value!r} here); rerun it as it was made, or give another --out"
            )
    if doc.get("robot_file", {}).get("text") != dumps_robot_file(rf):
        raise AdaptError(
            f"{out} was adapted to another robot file than {s.robot_file} (its text "
            "differs); give another --out"
        )
    for st in starts:
        if st.builtin is None:
            copy = load_gait(out / st.copy_name)
            if _doc_key(copy) != _doc_key(st.gait):
                what = st.source if st.role is None else f"the set's {st.role}"
                raise AdaptError(f"{what} changed since {out} was made; give another --out")


def _check_robot(s: AdaptSettings, rf: RobotFile, starts: list[Start], warn: LineFn) -> None:
    for st in starts:
        if st.gait.robot != rf.robot:
            what = st.source if st.role is None else f"{s.set}'s {st.role}"
            raise AdaptError(
                f"{s.robot_file} is a robot file of {rf.robot}, and {what} a gait of "
                f"{st.gait.robot}; adapt a gait of the robot the file identifies"
            )
    if not rf.params(s.mass_kg).servo.per_servo:
        warn(
            f"{s.robot_file} has no per-servo tables (evogait identify --per-servo writes "
            "them): adapting to its whole-robot values, without per-servo spread or "
            "dead-time shifts"
        )


def _plan(out: Path, s: AdaptSettings, rf: RobotFile, starts: list[Start], workers: int,
          say: LineFn) -> list[dict]:  # fmt: skip
    """The jobs of a new adaptation: each start's run config with its generations."""
    searched = [st for st in starts if _direction(s, st) is not None]
    share = s.minutes * 60.0 / max(1, len(searched))
    extra = (results.MAX_CANDIDATES + 2) * s.candidate_trials
    jobs = []
    for st in starts:
        direction = _direction(s, st)
        job: dict[str, Any] = {
            "role": st.role,
            "folder": st.folder,
            "source": st.source,
            "start": st.builtin or st.copy_name,
            "direction": direction,
            "config": None,
            "budget": None,
        }
        if direction is not None:

            def config(generations: int, st: Start = st, direction: str = direction):
                return adapt_config(
                    rf, _ref(out, st), st.gait, PROFILES[direction],
                    name=f"adapt-{st.role or 'gait'}", seed=s.seed, mass_kg=s.mass_kg,
                    compensate=s.compensate, generations=generations,
                    population=s.population, trials=s.trials, duration_s=s.duration_s,
                    workers=workers,
                )  # fmt: skip

            if s.generations is not None:
                budget = Budget(s.generations, 0.0, None, 0.0)
            else:
                say(f"timing one generation of {st.role or st.source} on this machine")
                budget = plan_generations(config(1), st.gait, share, extra)
            job["config"] = config(budget.generations).model_dump(mode="json")
            job["budget"] = budget.as_dict()
        jobs.append(job)
    return jobs


def _direction(s: AdaptSettings, st: Start) -> str | None:
    return s.direction if st.role is None else ROLE_DIRECTIONS[st.role]


def _create(out: Path, s: AdaptSettings, rf: RobotFile, starts: list[Start], command: str,
            workers: int, say: LineFn) -> dict:  # fmt: skip
    from evogait.atomic import check_tree, write_tree_atomic

    copies = {st.copy_name: _copy_text(st) for st in starts if st.builtin is None}
    out.absolute().parent.mkdir(parents=True, exist_ok=True)  # as `evolve --out` does
    check_tree(out, [MANIFEST, *copies])  # before the timing: a folder it may not write
    doc = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "settings": s.key(),
        "command": command,
        "robot_file": {"path": s.robot_file, "text": dumps_robot_file(rf)},
        "jobs": _plan(out, s, rf, starts, workers, say),
    }
    files = {MANIFEST: json.dumps(doc, indent=1, allow_nan=False) + "\n", **copies}
    write_tree_atomic(out, files, force=True)
    return doc


def adapt(
    out: str | Path,
    settings: AdaptSettings,
    *,
    command: str,
    workers: int = 2,
    progress_fn: Callable[[dict], None] | None = None,
    say_fn: LineFn | None = None,
    warn_fn: LineFn | None = None,
) -> dict:
    """Make (or continue) the adaptation in ``out`` to its end.

    Args:
      out: the adaptation's folder: new or empty, or one this made (resumed).
      settings: what to adapt, to which robot, on what budget.
      command: the command line, for the outputs' provenance (the first run's is kept).
      workers: evaluation threads (never change a result).
      progress_fn: each generation's log row (``evolve.runner.run_evolution``).
      say_fn: one line for each step (timing, each gait's search).
      warn_fn: one line for each warning.

    Returns:
      {"out", "jobs": [{role, folder, adapted, generations, start, result}], "set"}.
      AdaptError (or another InputError) for bad input, before anything is written.
    """
    out = Path(out)
    say = say_fn or (lambda line: None)
    warn = warn_fn or (lambda line: None)
    check_settings(settings)
    settings = resolved(settings)
    rf = load_robot_file(settings.robot_file)
    starts = starts_of(settings)
    _check_robot(settings, rf, starts, warn)
    doc = read_manifest(out)
    if doc is None:
        doc = _create(out, settings, rf, starts, command, workers, say)
    else:
        _check_same(out, doc, settings, rf, starts)
        say(f"continuing the adaptation in {out}")
    from evogait.adapt.finish import finish_job, write_set

    done = []
    searched = [j for j in doc["jobs"] if j["config"] is not None]
    for job in doc["jobs"]:
        if job["config"] is not None:
            k = searched.index(job) + 1
            gens = job["budget"]["generations"]
            what = job["role"] or job["source"]
            say(f"adapting {what} ({k}/{len(searched)}): {gens} generations")
        done.append(finish_job(out, doc, job, rf, workers, progress_fn, warn))
    set_dir = write_set(out, doc, done) if settings.set is not None else None
    return {"out": str(out), "jobs": done, "set": None if set_dir is None else str(set_dir)}


__all__ = [
    "FORMAT",
    "MANIFEST",
    "MAX_MINUTES",
    "AdaptError",
    "AdaptSettings",
    "adapt",
    "check_settings",
    "read_manifest",
    "resolved",
    "starts_of",
]
