"""Step 3 of the built-in gait `fast`: choose it from the last generations of step 2.

CMA-ES's ``best.json`` is the best of its last generation on that generation's 6 random
variants: one noisy draw. This validates the candidates instead. Every member of the
generations the run's checkpoints keep (the last 3: 48 gaits for population 16) is
played for 30 s on the nominal 1.7 kg robot and must meet the bar of issue 13: no fall,
at least 10 cm/s, a heading change under 15 degrees and |dy| under 10 % of dx. Those that
do are played on 30 random variants of the robot (the default ranges, seed 1; the
100-trial robustness report uses seed 0, so the choice is not scored on its own test),
and the one that survives most, then walks fastest (median speed over the variants),
is written as a gait file whose ``meta.selection`` records all of this.

Run from the repository root after steps 1 and 2 (about 3 minutes on 2 cores):
  python experiments/select_fast.py runs/fast_robust --out runs/fast.json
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

MASS_KG, DURATION_S = 1.7, 30.0
MIN_SPEED, MAX_HEADING_DEG, MAX_DRIFT = 0.10, 15.0, 0.10
TRIALS, SEED = 30, 1


def passes(m: dict) -> bool:
    return (
        not m["fell"]
        and m["speed_m_s"] >= MIN_SPEED
        and abs(m["heading_change_deg"]) < MAX_HEADING_DEG
        and abs(m["dy_m"]) < MAX_DRIFT * m["dx_m"]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the fast_robust run directory")
    parser.add_argument("--out", type=Path, required=True, help="gait file to write")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    cfg, _ = read_config(args.run)
    problem = make_run_problem(cfg, start_gait(cfg))
    scenario = Scenario.for_robot(MASS_KG, duration_s=DURATION_S)
    candidates = []
    for path in list_checkpoints(args.run):
        state = load_checkpoint(path)
        gaits = [problem.decode(g) for g in state["population"]]
        with Simulator(args.workers) as sim:
            scored = simulate_and_score(sim, gaits, scenario, FitnessConfig(distance="speed"))
        for i, (gait, s) in enumerate(zip(gaits, scored, strict=True)):
            if passes(s.metrics):
                candidates.append((path.name, i, gait, s.metrics))
    print(f"{len(candidates)} candidates meet the bar on the nominal robot")
    if not candidates:
        print("none meets the bar", file=sys.stderr)
        return 1
    ranked = []
    for name, i, gait, m in candidates:
        cycles = math.ceil(DURATION_S / gait.period_s)
        report = robustness(gait, TRIALS, RobotParams(mass_kg=MASS_KG), seed=SEED,
                            num_cycles=cycles, sensitivity_steps=0,
                            num_workers=args.workers)  # fmt: skip
        median = report["speed_m_s"]["median"]
        ranked.append((report["survived"], median, name, i, gait, m))
        drift = m["dy_m"] / m["dx_m"]
        print(f"{name} member {i:2d}: nominal {m['speed_m_s'] * 100:.1f} cm/s, "
              f"heading {m['heading_change_deg']:+.1f} deg, dy/dx {drift:+.3f}; "
              f"{report['survived']}/{TRIALS} variants survived, "
              f"median {median * 100:.1f} cm/s")  # fmt: skip
    survived, median, name, i, gait, m = max(ranked, key=lambda r: (r[0], r[1]))
    doc = gait_to_dict(gait, name="fast", meta={
        "selection": {
            "script": "experiments/select_fast.py", "run": cfg.name, "checkpoint": name,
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
