"""Transitions checked in simulation: start -> loop x N -> end, and every switch of gaits.

For a steering set (``--set``: builtin, stock:FILE.mtn or a set TOML; default the
built-in set and, beside it, the stock loops of ``tests/data/stock_typea/typea_loops.mtn``),
every chain below is compiled to a ``steer.Timeline`` (the transitions ``evogait
simulate --plan``, ``drive``, the motion-file set and the CM-530 program play) and played
at ``--mass`` (default 1.7 kg) on the nominal robot and on ``--trials`` random variants of
the default ``[randomise]`` ranges (trial t of key (seed, 0, 0), as ``evogait
robustness`` and ``benchmarks/steering.py`` draw them: every chain meets the same robots):

- ``start-end ROLE``: the ready pose, a ramp to the gait's mean pose, ``--cycles`` cycles
  (motion faded in over the first, out over the last), a ramp back to the ready pose;
- ``A->B``: A for 4 cycles, switched directly to B (A fades out to its mean pose, a ramp to
  B's mean pose, B fades in), B for 4 cycles, back to the ready pose; all 30 ordered
  pairs; with ``--via-ready`` the switch goes through the ready pose as well.

Printed per set: the chains that fell on the nominal robot (should be none), and the
survival over the variants of every chain, with the Wilson 95 % lower bound, and in
total. The peak target speed of every ramp is checked against the speed cap (the default,
``DEFAULT_SPEED_CAP``: 400 units, 4.65 rad/s) and printed.

Run: python benchmarks/transitions.py [--set SPEC ...] [--trials 20] [--mass 1.7]
         [--cycles 6] [--seed 0] [--via-ready] [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from evogait.errors import EvogaitError, InputError
from evogait.metrics import compute_metrics
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.robust.config import RandomiseConfig
from evogait.robust.sampler import apply, draws
from evogait.robust.stats import wilson_interval
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.steer import ROLES, GaitSet, Timeline, load_set, ready_pose, speed_cap_rad_s
from evogait.steer.timeline import SETTLE_S
from evogait.transfer.calibration import DEFAULT_SPEED_CAP

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SETS = ("builtin", f"stock:{ROOT / 'tests/data/stock_typea/typea_loops.mtn'}")
SPEED_CAP = DEFAULT_SPEED_CAP
SWITCH_CYCLES = 4


def chains(gaits: GaitSet, cycles: int, via_ready: bool) -> dict[str, Timeline]:
    """Name -> timeline of every chain of the module docstring."""
    cap = speed_cap_rad_s(SPEED_CAP)
    ready = ready_pose(gaits.spec)
    out: dict[str, Timeline] = {}
    for role in ROLES:
        tl = Timeline(ready, cap, gaits.spec)
        tl.hold(SETTLE_S, "ready")
        tl.play(gaits[role], cycles, label=role)
        tl.ramp_to(ready, "to ready")
        tl.hold(SETTLE_S, "ready")
        out[f"start-end {role}"] = tl
    for a, b in itertools.permutations(ROLES, 2):
        tl = Timeline(ready, cap, gaits.spec)
        tl.hold(SETTLE_S, "ready")
        tl.play(gaits[a], SWITCH_CYCLES, label=a)
        tl.play(gaits[b], SWITCH_CYCLES, via_ready=via_ready, label=b)
        tl.ramp_to(ready, "to ready")
        tl.hold(SETTLE_S, "ready")
        out[f"{a}->{b}"] = tl
    return out


def rollout(tl: Timeline, robot: RobotParams) -> dict[str, Any]:
    """Did the robot stand through the timeline? With its dx, dy, heading."""
    with Simulator(1) as sim:
        (traj,) = sim.run([tl], Scenario(robot=robot, duration_s=tl.period_s))
    z_fall, penalty = pose.fall_limits(build_model(robot))
    m = compute_metrics(traj, z_fall, penalty)
    return {
        "survived": not (m["fell"] or m["unstable"]),
        "time_to_fall_s": m.get("time_to_fall_s"),
        "dx_m": m["dx_m"],
        "dy_m": m["dy_m"],
        "heading_change_deg": m["heading_change_deg"],
    }


def measure(
    gaits: GaitSet,
    trials: int,
    mass_kg: float,
    cycles: int,
    seed: int,
    via_ready: bool,
    workers: int,
) -> dict[str, Any]:
    """Every chain on the nominal robot and the variants: per chain and in total."""
    tls = chains(gaits, cycles, via_ready)
    values = draws((seed, 0, 0), trials, RandomiseConfig())
    base = RobotParams(mass_kg=mass_kg, name=gaits.spec.name)
    robots = [base] + [apply(base, v) for v in values]
    jobs = [(name, r) for name in tls for r in robots]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(lambda job: rollout(tls[job[0]], job[1]), jobs))
    rows: dict[str, Any] = {}
    total_k = total_n = 0
    for i, name in enumerate(tls):
        nominal, *per_trial = results[i * len(robots) : (i + 1) * len(robots)]
        k = sum(o["survived"] for o in per_trial)
        total_k, total_n = total_k + k, total_n + len(per_trial)
        rows[name] = {
            "length_s": tls[name].period_s,
            "peak_ramp_speed_rad_s": tls[name].peak_speed_rad_s(),
            "nominal": nominal,
            "survived": k,
            "trials": len(per_trial),
            "survival_wilson_lo": wilson_interval(k, len(per_trial))[0] if per_trial else None,
        }
    return {
        "set": gaits.name,
        "chains": rows,
        "nominal_falls": [n for n, r in rows.items() if not r["nominal"]["survived"]],
        "survived": total_k,
        "rollouts": total_n,
        "survival_wilson_lo": wilson_interval(total_k, total_n)[0] if total_n else None,
        "peak_ramp_speed_rad_s": max(r["peak_ramp_speed_rad_s"] for r in rows.values()),
        "speed_cap_rad_s": speed_cap_rad_s(SPEED_CAP),
    }


def report(doc: dict[str, Any]) -> str:
    lines = [
        f"set {doc['set']}: {len(doc['chains'])} chains; nominal robot: "
        + ("every chain stood" if not doc["nominal_falls"] else f"FELL: {doc['nominal_falls']}"),
        f"  variants: {doc['survived']}/{doc['rollouts']} stood "
        f"(Wilson 95 % lower bound {doc['survival_wilson_lo']:.3f}); fastest ramp target "
        f"{doc['peak_ramp_speed_rad_s']:.2f} rad/s (cap {doc['speed_cap_rad_s']:.2f})",
    ]
    worst = sorted(doc["chains"].items(), key=lambda kv: kv[1]["survived"])[:5]
    lines.append(
        "  fewest standing: " + ", ".join(f"{n} {r['survived']}/{r['trials']}" for n, r in worst)
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", dest="sets", default=None)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--mass", type=float, default=1.7)
    parser.add_argument("--cycles", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--via-ready", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    try:
        if not 0 <= args.trials <= 1000 or not 2 <= args.cycles <= 100:
            raise InputError("--trials must be 0..1000 and --cycles 2..100")
        if not 0.1 <= args.mass <= 10.0 or not 1 <= args.workers <= 64:
            raise InputError("--mass must be 0.1..10 kg and --workers 1..64")
        sets = [load_set(s) for s in (args.sets or DEFAULT_SETS)]
    except EvogaitError as exc:
        print(f"transitions.py: error: {exc}", file=sys.stderr)
        return exc.exit_code
    t0 = time.perf_counter()
    docs = [
        measure(s, args.trials, args.mass, args.cycles, args.seed, args.via_ready, args.workers)
        for s in sets
    ]
    wall = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"sets": docs, "wall_s": wall, "settings": vars(args)}, allow_nan=False))
        return 0
    print(
        f"{args.mass:g} kg; nominal robot + {args.trials} variants (seed {args.seed}, default "
        f"ranges); switches {'via the ready pose' if args.via_ready else 'direct'}; "
        f"{wall:.0f} s on {args.workers} workers"
    )
    for doc in docs:
        print(report(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
