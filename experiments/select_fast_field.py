"""Choose issue 23's fast walk from the last generations of a field search.

CMA-ES's ``best.json`` is the best of one generation on that generation's K variants: K =
8 draws decide it, and until 2026-12-24 a kept start (``keep_start``) kept its generation-0
score, so experiments/fast_field_speed.toml ended "best: the start" while its population
walked faster (a robust run now scores the start on every generation's variants). This
validates the candidates instead: every member of the generations the run's
checkpoints keep is played for 20 s at 1.7 kg on 16 variants of the field ranges (seed 1;
the robustness table uses seed 0, so the choice is not scored on its own test), open
loop, and the one that survives most, then has the highest median speed, is written as
a gait file whose ``meta.selection`` records the choice; its 30 s on the nominal robot
(issue 23's straight-walk bar) is printed and recorded, not used to choose.

Run from the repository root after the search (about 5 minutes on 2 cores):
  python experiments/select_fast_field.py runs/fast_field_speed --out runs/fast_field.json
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
from evogait.robust.config import resolve_ranges
from evogait.robust.robustness import robustness
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario

MASS_KG, DURATION_S, NOMINAL_S = 1.7, 20.0, 30.0
TRIALS, SEED = 16, 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the field search's run directory")
    parser.add_argument("--out", type=Path, required=True, help="gait file to write")
    parser.add_argument("--name", default="fast-field", help="the gait's name")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    cfg, _ = read_config(args.run)
    problem = make_run_problem(cfg, start_gait(cfg))
    field = resolve_ranges("field")
    ranked = []
    for path in list_checkpoints(args.run):
        state = load_checkpoint(path)
        for i, genome in enumerate(state["population"]):
            gait = problem.decode(genome)
            cycles = math.ceil(DURATION_S / gait.period_s)
            r = robustness(gait, TRIALS, RobotParams(mass_kg=MASS_KG), field, SEED,
                           num_cycles=cycles, sensitivity_steps=0,
                           num_workers=args.workers)  # fmt: skip
            median, p10 = r["speed_m_s"]["median"], r["speed_m_s"]["p10"]
            ranked.append((r["survived"], median, p10, path.name, i, gait))
            print(f"{path.name} member {i:2d}: period {gait.period_s:.3f} s, "
                  f"{r['survived']}/{TRIALS} stood, median {median * 100:+.1f} cm/s, "
                  f"p10 {p10 * 100:+.1f} cm/s", flush=True)  # fmt: skip
    survived, median, p10, name, i, gait = max(ranked, key=lambda r: (r[0], r[1]))
    scenario = Scenario.for_robot(MASS_KG, duration_s=NOMINAL_S)
    with Simulator(1) as sim:
        (s,) = simulate_and_score(sim, [gait], scenario, FitnessConfig(distance="speed"))
    m = s.metrics
    doc = gait_to_dict(gait, name=args.name, meta={
        "selection": {
            "script": "experiments/select_fast_field.py", "run": cfg.name, "checkpoint": name,
            "member": i, "candidates": len(ranked), "validation": {
                "ranges": "field", "trials": TRIALS, "seed": SEED, "duration_s": DURATION_S,
                "survived": survived, "median_speed_m_s": median, "p10_speed_m_s": p10},
            "nominal_30s": m,
        }})  # fmt: skip
    atomic_write_json(args.out, doc)
    print(f"chose {name} member {i}: {survived}/{TRIALS} stood, median {median * 100:.1f} "
          f"cm/s, p10 {p10 * 100:.1f} cm/s; nominal 30 s: {m['speed_m_s'] * 100:.1f} cm/s, "
          f"heading {m['heading_change_deg']:+.1f} deg, dy {m['dy_m']:+.3f} m, "
          f"dx {m['dx_m']:+.3f} m, fell {m['fell']} -> {args.out}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
