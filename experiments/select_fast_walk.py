"""Choose the fast walk from the last generations of experiments/fast_walk_check.toml.

Every member of the generations the run's checkpoints keep (the last 3) is played for
30 s on the nominal 1.7 kg robot and scored against the fast walk's bars: no fall, at
least ``--min-speed`` (15 cm/s), a heading change under 15 degrees, |dy| under 10 % of
dx, and the walk check (``evogait.walkcheck``: both feet unloaded at most 2 % of the
time, each foot swinging at least 20 %, the torso above 80 % of its height). Those that
meet every bar are played on 30 random variants of the robot (the default ranges,
seed 1; the 100-trial robustness table uses seed 0, so the choice is not scored on its
own test), and the one that survives most, then walks fastest (median speed), is
written as a gait file whose ``meta.selection`` records all of this. Without one that
meets every bar it prints the nearest misses (fastest that passes the walk check,
fastest overall) and writes nothing.

Run from the repository root after the run (a few minutes on 2 cores):
  python experiments/select_fast_walk.py runs/fast_walk_check --out runs/fast.json
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from evogait.atomic import atomic_write_json
from evogait.evolve.checkpoint import list_checkpoints, load_checkpoint
from evogait.evolve.problem import make_run_problem, start_gait
from evogait.evolve.rundir import read_config
from evogait.fitness import FitnessConfig
from evogait.gait import gait_to_dict
from evogait.robot.params import RobotParams
from evogait.robust.robustness import robustness
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.walkcheck import check_of, describe

MASS_KG, DURATION_S = 1.7, 30.0
MAX_HEADING_DEG, MAX_DRIFT = 15.0, 0.10
TRIALS, SEED = 30, 1


def misses(m: dict, min_speed: float) -> list[str]:
    """The bars a nominal 30 s rollout misses (empty: it meets them all)."""
    out = []
    if m["fell"]:
        out.append("fell")
    if (m["speed_m_s"] or 0.0) < min_speed:
        out.append("speed")
    if abs(m["heading_change_deg"]) >= MAX_HEADING_DEG:
        out.append("heading")
    if not abs(m["dy_m"]) < MAX_DRIFT * m["dx_m"]:
        out.append("drift")
    if not m["walk"]["passes"]:
        out.append("walk check")
    return out


def line(name: str, i: int, m: dict) -> str:
    drift = m["dy_m"] / m["dx_m"] if m["dx_m"] else float("nan")
    return (
        f"{name} member {i:2d}: {m['speed_m_s'] * 100:.1f} cm/s, heading "
        f"{m['heading_change_deg']:+.1f} deg, dy/dx {drift:+.3f}, {describe(m['walk'])}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the fast_walk_check run directory")
    parser.add_argument("--out", type=Path, required=True, help="gait file to write")
    parser.add_argument("--min-speed", type=float, default=0.15, help="m/s (default 0.15)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    cfg, _ = read_config(args.run)
    problem = make_run_problem(cfg, start_gait(cfg))
    scenario = Scenario.for_robot(MASS_KG, duration_s=DURATION_S)
    played = []
    for path in list_checkpoints(args.run):
        state = load_checkpoint(path)
        gaits = [problem.decode(g) for g in state["population"]]
        with Simulator(args.workers) as sim:
            scored = simulate_and_score(sim, gaits, scenario, FitnessConfig(distance="speed"))
        for i, (gait, s) in enumerate(zip(gaits, scored, strict=True)):
            m = {**s.metrics, "walk": check_of(s.traj, s.z_fall_m)}
            played.append((path.name, i, gait, m, misses(m, args.min_speed)))
    candidates = [p for p in played if not p[4]]
    print(f"{len(candidates)} of {len(played)} members meet every bar on the nominal robot")
    if not candidates:
        walking = [p for p in played if "walk check" not in p[4] and "fell" not in p[4]]
        for label, pool in (("passing the walk check", walking), ("overall", played)):
            if pool:
                name, i, _, m, miss = max(pool, key=lambda p: p[3]["speed_m_s"] or -1)
                print(f"fastest {label}: {line(name, i, m)}; misses {', '.join(miss)}")
        return 1
    ranked = []
    for name, i, gait, m, _ in candidates:
        cycles = math.ceil(DURATION_S / gait.period_s)
        report = robustness(gait, TRIALS, RobotParams(mass_kg=MASS_KG), seed=SEED,
                            num_cycles=cycles, sensitivity_steps=0,
                            num_workers=args.workers)  # fmt: skip
        median = report["speed_m_s"]["median"]
        ranked.append((report["survived"], median, name, i, gait, m))
        print(f"{line(name, i, m)}; {report['survived']}/{TRIALS} variants survived, "
              f"median {median * 100:.1f} cm/s")  # fmt: skip
    survived, median, name, i, gait, m = max(ranked, key=lambda r: (r[0], r[1]))
    doc = gait_to_dict(gait, name="fast", meta={
        "selection": {
            "script": "experiments/select_fast_walk.py", "run": cfg.name, "checkpoint": name,
            "member": i, "nominal_30s": m, "validation": {
                "trials": TRIALS, "seed": SEED, "survived": survived,
                "median_speed_m_s": median},
            "candidates": len(candidates),
        }})  # fmt: skip
    atomic_write_json(args.out, doc)
    print(f"chose {name} member {i}: {survived}/{TRIALS} survived, median {median * 100:.1f} cm/s "
          f"-> {args.out}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
