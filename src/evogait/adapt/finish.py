"""One gait's adaptation run to its end, and what it leaves: adapted.json, candidates/, set/.

``finish_job`` continues (or starts) a job's search from the manifest's run config, then
scores its candidates on the residual trials of the robot as it is
(``results.residual_trials``: the candidate set's simulated speeds) and on new trials of
the search's own ranges (``results.search_trials``), hands on the candidate of the
highest search fitness there (``choose_adapted``), and writes the candidate set and,
last, ``adapted.json`` (its presence marks the job done: a rerun passes over it). A job
without a search (a turn of a steering set: no fitness scores one) writes its start
gait, compensated.
``write_set`` puts the six adapted gaits of a set into ``OUT/set/``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from evogait.adapt import results
from evogait.adapt.candidates import write_candidates
from evogait.errors import InputError
from evogait.gait import Gait, load_gait, save_gait
from evogait.robot.file import RobotFile

ADAPTED = "adapted.json"
CANDIDATES = "candidates"
SET_DIR = "set"
SET_FILE = "set.toml"


def _plain(value: Any) -> Any:
    """``value`` as JSON data (a robot file's provenance may hold TOML dates)."""
    return json.loads(json.dumps(value, default=str))


def made_by(doc: dict, job: dict, rf: RobotFile, shifts: dict, score: dict | None) -> dict:
    """The provenance of an adapted gait and its candidates (``meta.made_by``)."""
    s = doc["settings"]
    budget = job["budget"] or {}
    return _plain(
        {
            "command": doc["command"],
            "robot_file": {
                "path": doc["robot_file"]["path"],
                "name": rf.name,
                "robot": rf.robot,
                "made_by": rf.made_by,
            },
            "seed": s["seed"],
            "budget": {"minutes": s["minutes"], **budget},
            "generations": budget.get("generations", 0),
            "start_gait": job["source"],
            "role": job["role"],
            "direction": job["direction"],
            "compensate": s["compensate"],
            "shifts_s": {str(k): v for k, v in shifts.items()},
            "score": score,
        }
    )


def _summary(job: dict, adapted: Path) -> dict:
    meta = json.loads(adapted.read_text(encoding="utf-8")).get("meta", {}).get("made_by", {})
    return {
        "role": job["role"],
        "folder": job["folder"],
        "adapted": str(adapted),
        "generations": meta.get("generations"),
        "score": meta.get("score"),
    }


def _start(out: Path, job: dict) -> Gait:
    ref = job["start"]  # a built-in's name, else the copy in OUT
    return load_gait(out / ref if ref.endswith(".json") else ref)


def _run_dir(folder: Path, cfg) -> Path:  # noqa: ANN001 - a RunConfig
    """The job's run directory: made from the manifest's config, or that one's again."""
    from evogait.evolve.rundir import read_config
    from evogait.evolve.runner import create_run

    run_dir = folder / "run"
    if not run_dir.exists():
        folder.mkdir(exist_ok=True)
        return create_run(cfg, run_dir)
    held = read_config(run_dir)[0].model_dump(mode="json")
    want = cfg.model_dump(mode="json")
    held.pop("evaluation"), want.pop("evaluation")
    if held != want:
        raise InputError(f"{run_dir}: its config.json is not the one adapt.json gives it")
    return run_dir


def finish_job(
    out: Path,
    doc: dict,
    job: dict,
    rf: RobotFile,
    workers: int,
    progress_fn: Callable[[dict], None] | None,
    warn_fn: Callable[[str], None] | None,
) -> dict:
    """Run ``job`` of the manifest ``doc`` to its end (module docstring).

    Returns:
      {role, folder, adapted (path), generations, score}.
    """
    from evogait.evolve.config import parse_config
    from evogait.evolve.problem import start_gait
    from evogait.evolve.runner import run_evolution

    folder = out / job["folder"] if job["folder"] else out
    adapted = folder / ADAPTED
    if adapted.is_file():
        return _summary(job, adapted)
    s = doc["settings"]
    on, mass = bool(s["compensate"]), float(s["mass_kg"])
    name = f"adapted-{job['role'] or Path(job['source']).stem}"
    if job["config"] is None:  # compensated only
        gait, shifts = results.played(_start(out, job), rf, on, mass)
        folder.mkdir(exist_ok=True)
        save_gait(gait, adapted, name=name, meta={"made_by": made_by(doc, job, rf, shifts, None)})
        return _summary(job, adapted)
    cfg = parse_config(job["config"], f"{out / 'adapt.json'}: {job['folder'] or 'the'} run")
    run_dir = _run_dir(folder, cfg)
    run_evolution(run_dir, progress_fn=progress_fn, execution={"workers": workers}, warn_fn=warn_fn)
    template = start_gait(cfg)
    found = results.gather(run_dir, cfg, template)
    plays = [results.played(g, rf, on, mass) for _, g, _ in found]
    names = [n for n, _, _ in found]
    gaits = [g for g, _ in plays]
    raw_start = on and any(plays[0][1].values())  # the start as given differs from played
    num = int(s["candidate_trials"])
    scores = results.residual_trials(
        gaits + ([template] if raw_start else []), rf, cfg, num, workers
    )
    at = names.index("start") if "start" in names else 0  # a start never beaten is the result
    fresh = results.search_trials([g for _, g, _ in found], cfg, num, workers)
    pick = choose_adapted(fresh)
    score = {
        "trials": num,
        "ranges": "residual (adapt.ranges.residual_ranges of the identified robot)",
        "start": (scores[-1] if raw_start else scores[at]).as_dict(),
        "start_played": scores[at].as_dict(),
        "adapted": scores[pick].as_dict(),
        "chosen": names[pick],
        "chosen_by": CHOSEN_BY,
        "search_trials": {n: f.fitness for n, f in zip(names, fresh, strict=True)},
    }
    provenance = made_by(doc, job, rf, plays[pick][1], score)
    as_played = [(n, g, meta) for (n, _, meta), g in zip(found, gaits, strict=True)]
    entries = results.candidates_of(as_played, scores[: len(found)], [sh for _, sh in plays])
    write_candidates(folder / CANDIDATES, entries, rf.robot, provenance, force=True)
    save_gait(gaits[pick], adapted, name=name, meta={"made_by": provenance})
    return _summary(job, adapted)


CHOSEN_BY = (
    "the search's fitness on new trials of the search's own ranges (adapt.results."
    "search_trials), the highest"
)


def choose_adapted(fresh: list) -> int:  # noqa: ANN001 - TrialScores
    """The candidate the adaptation hands on: the highest of the search's fitness on new
    trials of its own ranges (the first of equals; one that is not finite never).

    The run's best is the best of a generation's K shared trials over every generation,
    so its fitness is the luckiest draw of many (on a synthetic robot its new-trial
    fitness was 0.066 against 0.111 for CMA-ES's mean, and it fell in 5 of 30 trials on
    the true robot where the mean fell in 1)."""
    values = [-float("inf") if f.fitness is None else f.fitness for f in fresh]
    return max(range(len(values)), key=lambda i: (values[i], -i))


def write_set(out: Path, doc: dict, done: list[dict]) -> Path:
    """``OUT/set/``: set.toml naming the six adapted gaits, and the gaits (as written)."""
    from evogait.atomic import write_tree_atomic

    set_dir = out / SET_DIR
    if (set_dir / SET_FILE).is_file():
        return set_dir
    files = {}
    lines = [
        "# The steering set adapted by `evogait adapt` (see ../adapt.json):",
        f"#   {' '.join(str(doc['command']).split())}",
        'base = "builtin"',
        "",
        "[gaits]",
    ]
    for entry in done:
        role = entry["role"]
        files[f"{role}.json"] = Path(entry["adapted"]).read_text(encoding="utf-8")
        lines.append(f'{role} = "{role}.json"')
    files[SET_FILE] = "\n".join(lines) + "\n"
    return write_tree_atomic(set_dir, files, force=True)


__all__ = [
    "ADAPTED",
    "CANDIDATES",
    "SET_DIR",
    "SET_FILE",
    "choose_adapted",
    "finish_job",
    "made_by",
    "write_set",
]
