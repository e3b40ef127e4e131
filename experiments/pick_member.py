"""Write one member of a run's checkpoint as a gait file (the start of a next search step).

Run from the repository root, e.g. the start of experiments/fast_walk_check2.toml:
  python experiments/pick_member.py runs/fast_walk_check s00_g000038.npz 14 \
      --out runs/fast_walk_check_stage1.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evogait.evolve.checkpoint import load_checkpoint
from evogait.evolve.problem import make_run_problem, start_gait
from evogait.evolve.rundir import read_config
from evogait.gait import save_gait


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("checkpoint", help="file name under RUN/checkpoints")
    parser.add_argument("member", type=int)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    cfg, _ = read_config(args.run)
    problem = make_run_problem(cfg, start_gait(cfg))
    state = load_checkpoint(args.run / "checkpoints" / args.checkpoint)
    save_gait(problem.decode(state["population"][args.member]), args.out)
    print(f"{args.run.name} {args.checkpoint} member {args.member} -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
