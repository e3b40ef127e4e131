"""True vs fitted parameters of `evogait identify` on synthetic recordings.

A robot with known, non-default parameters (tests/identify/ground_truth.py) records a
step test on the stand (knee 13, slopes 16/32/64, 100 Hz) and one cycle of a sway gait
on the floor (10 leg servos, 50 Hz), whole ticks with +-1 tick noise. Two fits:

  joint:  kp, damping, latency, torso_com from both recordings at once
  staged: kp, damping, latency from the step test, then torso_com from the gait

Usage: PYTHONPATH=src python benchmarks/identification.py [--restarts 3] [--max-evals 300]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identify"))
from ground_truth import TRUTH  # noqa: E402

from evogait.identify import identify, synthetic  # noqa: E402
from evogait.identify.space import Space  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--restarts", type=int, default=3)
    ap.add_argument("--max-evals", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    step, gait = synthetic.step_recording(rng, TRUTH), synthetic.gait_recording(rng, TRUTH)
    names = ("kp", "damping", "latency", "torso_com")
    truth = Space(names, TRUTH).values(TRUTH)
    kw = {"seed": args.seed, "restarts": args.restarts, "max_evals": args.max_evals}

    t = time.perf_counter()
    joint = identify([step, gait], names, **kw)
    t_joint = time.perf_counter() - t
    t = time.perf_counter()
    servo = identify([step], names[:3], **kw)
    body = identify([gait], names[3:], nominal=servo.params, **kw)
    t_staged = time.perf_counter() - t
    staged = np.concatenate([servo.fitted, body.fitted])
    lo = np.concatenate([servo.spread_min, body.spread_min])
    hi = np.concatenate([servo.spread_max, body.spread_max])

    print(f"restarts {args.restarts}, max evals {args.max_evals} per restart, seed {args.seed}")
    print(f"{'parameter':<16}{'nominal':>10}{'true':>10}{'joint':>10}{'staged':>10}  joint spread")
    for i, label in enumerate(joint.labels):
        print(
            f"{label:<16}{joint.nominal[i]:>10.4g}{truth[i]:>10.4g}{joint.fitted[i]:>10.4g}"
            f"{staged[i]:>10.4g}  {joint.spread_min[i]:.4g} .. {joint.spread_max[i]:.4g}"
            f"  (staged {lo[i]:.4g} .. {hi[i]:.4g})"
        )
    print(
        f"joint:  error {joint.error_before:.3f} -> {joint.error_after:.3f} ticks RMS, "
        f"{joint.evaluations} evaluations, {t_joint:.0f} s"
    )
    print(
        f"staged: step {servo.error_before:.3f} -> {servo.error_after:.3f}, gait "
        f"{body.error_before:.3f} -> {body.error_after:.3f} ticks RMS, "
        f"{servo.evaluations + body.evaluations} evaluations, {t_staged:.0f} s"
    )
    print("noise floor (+-1 tick uniform, rounded): 0.65 ticks RMS")


if __name__ == "__main__":
    main()
