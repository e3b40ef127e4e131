"""Choose a steering gait from the last generations of its walk-check search.

Every member of the generations the run's checkpoints keep (the last 3) is played for
30 s on the nominal 1.7 kg robot. A member qualifies when it stands, passes the walk
check (``evogait.walkcheck``) and meets its role's nominal bar: ``backward`` at least
``--min-speed`` backward (default 9 cm/s, the stock backward loop's median); a
sidestep at least 2 cm/s sideways in its direction with |heading change| under 20
degrees. Among those (else among all that stand and pass the walk check) the one with
the most progress in its direction, less 0.002 m/s per degree of heading change, is
written as a gait file named for the role, with ``meta.selection`` (checkpoint, member,
the nominal numbers and walk check, how many qualified). The choice is then judged by
benchmarks/steering.py over 100 random robots.

  python experiments/select_walk_check.py runs/backward_walk_check --role backward \
      --out runs/backward.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evogait.atomic import atomic_write_json
from evogait.evolve.checkpoint import list_checkpoints, load_checkpoint
from evogait.evolve.problem import make_run_problem, start_gait
from evogait.evolve.rundir import read_config
from evogait.fitness import FitnessConfig
from evogait.gait import gait_to_dict
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.walkcheck import check_of, describe

MASS_KG, DURATION_S = 1.7, 30.0
SIDE_SPEED, SIDE_HEADING_DEG, HEADING_COST = 0.02, 20.0, 0.002
ROLES = {"backward": (0, -1), "side-left": (1, 1), "side-right": (1, -1)}
"""role -> (axis of progress: 0 = dx, 1 = dy; its sign)."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--role", choices=sorted(ROLES), required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--min-speed", type=float, default=0.09, help="backward bar, m/s")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    axis, sign = ROLES[args.role]
    cfg, _ = read_config(args.run)
    problem = make_run_problem(cfg, start_gait(cfg))
    scenario = Scenario.for_robot(MASS_KG, duration_s=DURATION_S)
    pool, qualified = [], []
    for path in list_checkpoints(args.run):
        state = load_checkpoint(path)
        gaits = [problem.decode(g) for g in state["population"]]
        with Simulator(args.workers) as sim:
            scored = simulate_and_score(sim, gaits, scenario, FitnessConfig(distance="speed"))
        for i, (gait, s) in enumerate(zip(gaits, scored, strict=True)):
            m = {**s.metrics, "walk": check_of(s.traj, s.z_fall_m)}
            if m["fell"] or m["unstable"] or not m["walk"]["passes"]:
                continue
            progress = sign * (m["dx_m"], m["dy_m"])[axis] / DURATION_S
            heading = abs(m["heading_change_deg"])
            entry = (progress - HEADING_COST * heading, path.name, i, gait, m, progress)
            pool.append(entry)
            if args.role == "backward":
                ok = progress >= args.min_speed
            else:
                ok = progress >= SIDE_SPEED and heading < SIDE_HEADING_DEG
            if ok:
                qualified.append(entry)
    print(f"{len(qualified)} members meet the {args.role} bar and the walk check; "
          f"{len(pool)} stand and pass the walk check")  # fmt: skip
    if not pool:
        print("no member stands and passes the walk check", file=sys.stderr)
        return 1
    _, name, i, gait, m, progress = max(qualified or pool, key=lambda e: e[0])
    print(f"chose {name} member {i}: {progress * 100:+.1f} cm/s {args.role}, heading "
          f"{m['heading_change_deg']:+.1f} deg; {describe(m['walk'])}")  # fmt: skip
    doc = gait_to_dict(gait, name=args.role, meta={
        "selection": {
            "script": "experiments/select_walk_check.py", "run": cfg.name, "checkpoint": name,
            "member": i, "nominal_30s": m, "qualified": len(qualified),
            "standing_and_walking": len(pool),
        }})  # fmt: skip
    atomic_write_json(args.out, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
