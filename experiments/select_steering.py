"""The steering built-ins (issue 21): choose backward, turns and sidesteps from a repertoire.

The archive of a repertoire run (``experiments/repertoire.toml``) holds one gait per cell
of forward speed x turn rate x lateral speed, each measured over 8 s as the median over 4
random variants. That is a noisy, short measurement, so this validates instead. For each
target the cells are ranked by what the target needs, among those that do little else:

  backward    most negative forward speed, |turn| < 3 deg/s, |lateral| < 2 cm/s
  turn-left   largest turn rate,  |forward| < 4 cm/s
  turn-right  most negative turn rate, |forward| < 4 cm/s
  side-left   lateral >= 2 cm/s, smallest |turn| (a sidestep must not turn), |forward| < 4 cm/s
  side-right  lateral <= -2 cm/s, likewise

The top ``--candidates`` of each (default 6) are played 30 s at 1.7 kg on the nominal
robot and on ``--trials`` validation variants (default 20, seed 1; benchmarks/steering.py,
which reports the result, uses seed 0, so no gait is chosen on its own test), beside the
stock loop it replaces on the same variants. The chosen one is the candidate that meets the
bar of benchmarks/steering.py (survival >= 95 %, and the stock loop's median beaten, or for
a sidestep >= 2 cm/s sideways with median |heading change| < 20 deg) with the best median;
where none does, the one that survives most, then comes nearest to the bar (its
``meta.selection.bar_met`` is then false). Each is written as OUT/<target>.json with
``meta.selection`` (cell, archive values, nominal and validation numbers) and
``meta.made_by``.

Run from the repository root after the repertoire run (about 5 minutes on 2 cores):
  python experiments/select_steering.py runs/repertoire --out runs/steering

``--candidate TARGET=GAIT_FILE`` (repeatable) validates gait files instead of the archive's
cells for that target, the same way (the refined gaits of experiments/refine_*.toml):
  python experiments/select_steering.py runs/repertoire --out runs/steering_refined \
      --candidate backward=runs/refine_backward/best.json
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from evogait.atomic import atomic_write_json
from evogait.evolve.checkpoint import list_checkpoints, load_checkpoint
from evogait.evolve.problem import make_run_problem, start_gait
from evogait.evolve.restore import check_checkpoint
from evogait.evolve.rundir import read_config
from evogait.gait import gait_to_dict, load_gait
from evogait.robust.config import RandomiseConfig

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("steering", ROOT / "benchmarks/steering.py")
steering = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(steering)

MASS_KG, DURATION_S, SEED = 1.7, 30.0, 1
TARGETS = ("backward", "turn-left", "turn-right", "side-left", "side-right")


def ranked(target: str, m: np.ndarray) -> np.ndarray:
    """Archive rows (measures (F, 3): forward m/s, turn deg/s, lateral m/s) for ``target``,
    best first."""
    fwd, turn, lat = m[:, 0], m[:, 1], m[:, 2]
    if target == "backward":
        ok, key = (np.abs(turn) < 3) & (np.abs(lat) < 0.02), fwd
    elif target == "turn-left":
        ok, key = np.abs(fwd) < 0.04, -turn
    elif target == "turn-right":
        ok, key = np.abs(fwd) < 0.04, turn
    else:
        sign = 1.0 if target == "side-left" else -1.0
        ok, key = (sign * lat >= 0.02) & (np.abs(fwd) < 0.04), np.abs(turn)
    rows = np.flatnonzero(ok)
    return rows[np.argsort(key[rows], kind="stable")]


def nearness(bar: dict) -> float:
    """How far a gait is from its bar's median (0 when it meets it), in the key's units."""
    if bar["value"] is None or bar["target"] is None:
        return float("inf")
    sign = steering.BAR_RULES[bar["loop"]][1]
    return max(0.0, sign * (bar["target"] - bar["value"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the repertoire run directory")
    parser.add_argument("--out", type=Path, required=True, help="folder for the gait files")
    parser.add_argument("--candidates", type=int, default=6)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--candidate", action="append", default=[], metavar="TARGET=FILE")
    parser.add_argument("--targets", default=",".join(TARGETS), help="comma-separated")
    args = parser.parse_args(argv)
    files: dict[str, list[str]] = {}
    for pair in args.candidate:
        target, _, file = pair.partition("=")
        if target not in TARGETS or not file:
            sys.exit(f"--candidate: TARGET=FILE with TARGET one of {TARGETS}, got {pair!r}")
        files.setdefault(target, []).append(file)
    cfg, _ = read_config(args.run)
    template = start_gait(cfg)
    path = list_checkpoints(args.run)[-1]
    state = load_checkpoint(path)
    check_checkpoint(state, cfg, template, str(path))  # the archive is the run's
    arrays = state["strategy_state"]
    if tuple(cfg.search.repertoire.descriptors) != ("forward_speed", "turn_rate", "lateral_speed"):
        sys.exit("the run's descriptors must be forward_speed, turn_rate, lateral_speed")
    problem = make_run_problem(cfg, template)
    stock = steering.stock_gaits(steering.DEFAULT_MTN)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    args.out.mkdir(parents=True, exist_ok=True)
    chosen = [t for t in args.targets.split(",") if t]
    if not set(chosen) <= set(TARGETS):
        sys.exit(f"--targets: from {TARGETS}, got {args.targets!r}")
    for target in files or chosen:
        rows = [] if files else list(ranked(target, arrays["measures"])[: args.candidates])
        gaits = {target: stock[target]}
        for r in rows:
            gaits[f"cell{int(arrays['cells'][r])}"] = problem.decode(arrays["elites"][r][None])
        for k, file in enumerate(files.get(target, [])):
            gaits[f"file{k}"] = load_gait(file)
        print(f"{target}: {len(rows)} candidates, {args.trials} variants each", flush=True)
        measured = steering.measure(
            gaits, args.trials, MASS_KG, DURATION_S, RandomiseConfig(), SEED,
            num_workers=args.workers,
        )  # fmt: skip
        scored = []
        names = [f"cell{int(arrays['cells'][r])}" for r in rows]
        names += [f"file{k}" for k in range(len(files.get(target, [])))]
        for r, name in zip(rows + [None] * (len(names) - len(rows)), names, strict=True):
            bar = steering.bar_check(name, target, measured)
            scored.append(
                (
                    not bar["passed"],
                    -bar["survival"],
                    nearness(bar),
                    -abs(bar["value"] or 0),
                    r,
                    name,
                    bar,
                )
            )
            print(f"  {name}: survival {bar['survival']:.2f}, {bar['key']} {bar['value']}, "
                  f"stock {bar['target']}, passed {bar['passed']}", flush=True)  # fmt: skip
        if not scored:
            print(f"  no cell of the archive is a {target} candidate", flush=True)
            continue
        *_, r, name, bar = min(scored, key=lambda s: s[:4])
        if r is None:  # a gait file: where it came from is in its own meta
            k = int(name[len("file") :])
            meta_of = json.loads(Path(files[target][k]).read_text()).get("meta", {})
            origin = {"file": files[target][k], "file_meta": meta_of}
        else:
            origin = {
                "run": cfg.name,
                "checkpoint": path.name,
                "generation": state["generation"],
                "cell": int(arrays["cells"][r]),
                "archive": {
                    "forward_speed_m_s": float(arrays["measures"][r][0]),
                    "turn_rate_deg_s": float(arrays["measures"][r][1]),
                    "lateral_speed_m_s": float(arrays["measures"][r][2]),
                    "objective": float(arrays["objective"][r]),
                    "survival": float(arrays["survival"][r]),
                    "power_w": float(arrays["power_w"][r]),
                },
            }
        commands = [
            "evogait import tests/data/stock_typea/typea_loops.mtn --pages ... "
            "--out runs/stock/<loop>.json (the seeds; experiments/repertoire.toml)",
            "evogait evolve experiments/repertoire.toml --out runs/repertoire",
            "python experiments/select_steering.py runs/repertoire --out runs/steering",
        ]
        if r is None:  # how the file was made is in selection.file_meta
            commands += [
                f"(the candidate {files[target][k]}, made as its meta says)",
                "python experiments/select_steering.py runs/repertoire --out "
                f"{args.out} --candidate {target}={files[target][k]}",
            ]
        meta = {
            "selection": {
                "script": "experiments/select_steering.py",
                **origin,
                "nominal_30s": measured[name]["nominal"],
                "validation": {
                    "trials": args.trials,
                    "seed": SEED,
                    **measured[name]["variants"],
                },  # fmt: skip
                "stock_validation": measured[target]["variants"],
                "bar": bar,
                "bar_met": bar["passed"],
                "candidates": len(scored),
            },
            "made_by": {
                "optimiser": "repertoire (pyribs CMA-MAE), representation 'oscillator' "
                "(asymmetric, 4 harmonics, shoulder pitch and hip yaw driven), period evolved",
                "commands": commands,
                "commit_of_the_code": commit,
                "seed": cfg.seed,
                "config": cfg.model_dump(mode="json"),
            },
        }
        gait = gaits[name]
        atomic_write_json(args.out / f"{target}.json", gait_to_dict(gait, name=target, meta=meta))
        print(f"  -> {args.out / f'{target}.json'} ({name}, bar met: {bar['passed']})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
