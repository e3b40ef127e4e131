"""Walking to a goal: the goal-seeking controller's bars over random robots.

Measured 2026-12-24 on a shared 2-core AMD EPYC (other jobs running; 128 s), MuJoCo 4.0.1,
evogait at 7fae513 (the turn look-ahead stops at the first turn past the goal), with
``nice -n 10 python benchmarks/drive_goal.py --json`` (the defaults: 30 trials, 90 s, 1.7 kg,
seed 0, 2 workers; the table is this script's ``table`` of that JSON, as the run without
``--json`` prints it):

    bar goal          set     reached    % W. lo   time  error   lat. falls  bar
        (X, Y)                              95 %      s      m      m        >= 90%
    a   (1.5, 1) m    builtin  30/30  100% 0.886   32.3  0.047  0.028     0  PASS
    a   (1.5, 1) m    stock    30/30  100% 0.886   30.5  0.052  0.027     0  PASS
    b   (3, 0) m      builtin  30/30  100% 0.886   37.0  0.066  0.055     0  PASS
    b   (3, 0) m      stock    30/30  100% 0.886   43.0  0.054  0.041     0  PASS

(time: median time to reach, s; error, lat.: median final distance and lateral error,
m.) The largest final errors were 0.083 / 0.089 m (a) and 0.118 / 0.096 m (b), the
largest lateral error 0.109 m. (Before 7fae513: 34.1 / 30.5 s (a), 37.0 / 44.2 s (b).)
On 30 other variants (``--seed 1``): every bar 30/30, median times (builtin / stock)
31.1 / 32.6 s (a), 35.1 / 44.5 s (b); before 7fae513 32.2 / 32.6 s and 35.1 / 44.9 s.
On 100 other variants at 3ecc7d0 (before the fix; ``--trials 100 --seed 1``, 526 s; the
controller was developed on seed 0): (a) builtin 99/100 (Wilson 0.946), stock 100/100
(0.963); (b) 100/100 both; median times 33.1 / 32.7 s (a), 37.1 / 44.1 s (b).

What limits it: the gaits on some variants, not the rules. The slowest reached drive,
builtin (b) on seed 0's trial 23, took 89.0 s: there ``turn-right`` turns 7 degrees a
cycle instead of the nominal 47, and the forward walk veers left; the drive rescales
the turn after each stretch (``steer.drive``) and turns in longer stretches, but every
correction costs a fade-out, a ramp and a fade-in. The one miss of the 100 (seed 1,
trial 61, builtin (a): 1.1 m in 90 s) is a variant on which ``turn-left`` entered
straight from the forward walk turns 6 degrees a cycle (38 from the ready pose on the
same robot, 23 when the switch goes through the ready pose). The stock sidesteps move
about 1 cm a cycle, under the controller's 3 cm (``min_side_m``), so near the goal the
stock set turns and walks instead of sidestepping.

Two bars, each on the same ``--trials`` random variants (default ``[randomise]`` ranges,
``--mass`` 1.7 kg, trial t of key (seed, 0, 0) drawn and applied exactly as
``evogait robustness`` and ``benchmarks/steering.py`` draw them), for the built-in
steering set and for the stock Type A loops (``stock:`` the fixture cut from the stock
``BIO_PRM_HumanoidTypeA_en.mtn``, ``--mtn``) side by side:

- (a) goal 1.5 m ahead and 1.0 m to the left: reached (standing in the ready pose after
  stopping, P within 0.15 m of the goal) within ``--max-time`` 90 s of simulated time in
  at least 90 % of the trials;
- (b) goal 3 m straight ahead, reached within 0.2 m (so the lateral error, across the
  start heading, is at most 0.2 m) in at least 90 % of the trials; the median final
  lateral error is reported beside.

Per bar and set: reached count and fraction with the Wilson 95 % lower bound
(``robust.stats.wilson_interval``), the median time to reach (over the reached trials),
the median final error and lateral error (over all trials, m), the falls. Each drive is
``evogait drive --goal X,Y --tolerance T`` (``steer.drive.drive``): the role effects
measured once per set on the nominal robot, then the controller's decisions at every
cycle boundary from the torso's pose. Nothing here is tuned: gaits and physics are the
set's and the robot's. Trials run on ``--workers`` threads, each on its own simulator,
gathered in order: the worker count never changes a number.

Run: nice python benchmarks/drive_goal.py [--trials 30] [--max-time 90] [--mass 1.7]
         [--seed 0] [--ranges FILE|default|field] [--workers 2]
         [--mtn tests/data/stock_typea/typea_loops.mtn] [--json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from evogait.cli.common import SEED, OneLineArgumentParser, argparse_number
from evogait.errors import EvogaitError, InputError
from evogait.evaluate.config import MAX_WORKERS
from evogait.robot.params import RobotParams, check_mass_kg
from evogait.robust import RandomiseConfig
from evogait.robust.config import resolve_ranges
from evogait.steer import load_set
from evogait.steer.drive import (
    MAX_TIME_S,
    DriveConfig,
    drive_trials,
    summary,
    trial_robots,
)
from evogait.steer.effects import measure_effects

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MTN = ROOT / "tests/data/stock_typea/typea_loops.mtn"
"""The fixture cut from the stock BIO_PRM_HumanoidTypeA_en.mtn (its README says how)."""
BARS: dict[str, dict[str, Any]] = {
    "a": {"goal": (1.5, 1.0), "tolerance_m": 0.15, "what": "1.5 m ahead, 1.0 m left"},
    "b": {"goal": (3.0, 0.0), "tolerance_m": 0.2, "what": "3 m straight ahead"},
}
"""The issue's two goals and their tolerances."""
REACHED_BAR = 0.9
"""Least reached fraction of a bar."""
MAX_BENCH_TRIALS = 1000


def _trial_json(result) -> dict[str, Any]:  # noqa: ANN001 - steer.drive.DriveResult
    """A trial's JSON without its path."""
    doc = result.to_json()
    doc.pop("path")
    return doc


def measure(
    sets: dict[str, str],
    trials: int,
    mass_kg: float,
    max_time_s: float,
    ranges: RandomiseConfig,
    seed: int,
    num_workers: int = 2,
    progress_fn: Callable[[str, int, int], None] | None = None,
) -> dict[str, dict[str, dict[str, Any]]]:
    """Every bar for every set, on the same trials.

    Args:
      sets: name -> steering set spec (``builtin``, ``stock:FILE.mtn``), in table order.
      trials: random variants per bar and set.
      mass_kg: robot mass.
      max_time_s: simulated seconds a drive may take.
      ranges: the ``[randomise]`` ranges.
      seed: root seed of the variants.
      num_workers: threads; never changes a number.
      progress_fn: progress_fn(what, done, total).

    Returns:
      bar -> set name -> {'summary', 'per_trial' (trial JSON without the path),
      'passed'}.
    """
    base = RobotParams(mass_kg=mass_kg)
    robots = trial_robots(base, trials, seed, ranges)
    out: dict[str, dict[str, dict[str, Any]]] = {bar: {} for bar in BARS}
    for name, spec in sets.items():
        gaits = load_set(spec)
        effects = measure_effects(gaits, base)
        for bar, b in BARS.items():
            cfg = DriveConfig(b["goal"], max_time_s=max_time_s, tolerance_m=b["tolerance_m"])
            what = f"bar {bar}, {name}"
            results = drive_trials(
                gaits, robots, cfg, effects, num_workers,
                None if progress_fn is None else lambda d, t, w=what: progress_fn(w, d, t),
            )  # fmt: skip
            s = summary(results)
            out[bar][name] = {
                "summary": s,
                "per_trial": [_trial_json(r) for r in results],
                "passed": s["reached_fraction"] >= REACHED_BAR,
            }
    return out


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _goal(bar: str) -> str:
    x, y = BARS[bar]["goal"]
    return f"({x:g}, {y:g}) m"


def table(rows: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The bars side by side per set, fixed width (at most 100 columns)."""
    names = list(next(iter(rows.values())))
    width = max(len("set"), *(len(n) for n in names))
    lines = [
        f"{'bar':<3} {'goal':<13} {'set':<{width}} {'reached':>7} {'%':>4} {'W. lo':>5} "
        f"{'time':>6} {'error':>6} {'lat.':>6} {'falls':>5}  bar",
        f"{'':<3} {'(X, Y)':<13} {'':<{width}} {'':>7} {'':>4} {'95 %':>5} "
        f"{'s':>6} {'m':>6} {'m':>6} {'':>5}  >= {REACHED_BAR:.0%}",
    ]
    for bar, per_set in rows.items():
        for name, r in per_set.items():
            s = r["summary"]
            lines.append(
                f"{bar:<3} {_goal(bar):<13} {name:<{width}} "
                f"{s['reached']:>3}/{s['trials']:<3} {s['reached_fraction']:>4.0%} "
                f"{s['reached_wilson_lo']:>5.3f} {_num(s['median_time_to_reach_s'], '.1f'):>6} "
                f"{_num(s['median_final_error_m'], '.3f'):>6} "
                f"{_num(s['median_lateral_error_m'], '.3f'):>6} {s['falls']:>5}  "
                f"{'PASS' if r['passed'] else 'FAIL'}"
            )
    return "\n".join(lines)


# -------------------------------------------------------------------- CLI
def build_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = OneLineArgumentParser(prog="drive_goal.py", description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=argparse_number(int, 1, MAX_BENCH_TRIALS), default=30)
    ap.add_argument(
        "--max-time", type=argparse_number(float, 1.0, MAX_TIME_S), default=90.0,
        help="simulated s a drive may take",
    )  # fmt: skip
    ap.add_argument("--mass", type=argparse_number(float), default=1.7, help="robot mass in kg")
    ap.add_argument("--seed", type=argparse_number(int, SEED.lo, SEED.hi), default=0)
    ap.add_argument(
        "--ranges", default=None, help="TOML/JSON [randomise] table, or default or field"
    )
    ap.add_argument(
        "--workers", type=argparse_number(int, 1, MAX_WORKERS), default=2, help="threads"
    )
    ap.add_argument("--mtn", default=str(DEFAULT_MTN), help="Type A motion file")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = build_args(argv)
    sets = {"builtin": "builtin", "stock": f"stock:{args.mtn}"}
    try:
        try:
            mass = check_mass_kg(args.mass)
        except ValueError as exc:
            raise InputError(f"--mass: {exc}, got {args.mass:g}") from None
        ranges = resolve_ranges(args.ranges)
        for spec in sets.values():
            load_set(spec)  # a bad --mtn: one line before any rollout
    except EvogaitError as exc:
        print(f"drive_goal.py: error: {exc}", file=sys.stderr)
        return exc.exit_code
    last = {"t": 0.0}

    def progress(what: str, done: int, total: int) -> None:
        now = time.monotonic()
        if done == total or now - last["t"] > 10.0:
            last["t"] = now
            print(f"drive_goal: {what}: {done}/{total} trials", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    rows = measure(
        sets, args.trials, mass, args.max_time, ranges, args.seed, args.workers, progress
    )
    wall_s = time.perf_counter() - t0
    settings = {
        "sets": sets,
        "mtn_sha256": hashlib.sha256(Path(args.mtn).read_bytes()).hexdigest(),
        "bars": {
            bar: {"goal_m": list(b["goal"]), "tolerance_m": b["tolerance_m"]}
            for bar, b in BARS.items()
        },
        "reached_bar": REACHED_BAR,
        "mass_kg": mass,
        "max_time_s": args.max_time,
        "trials": args.trials,
        "seed": args.seed,
        "workers": args.workers,
        "ranges": ranges.model_dump(mode="json"),
    }
    if args.json:
        print(json.dumps({"settings": settings, "bars": rows, "wall_s": wall_s}, allow_nan=False))
        return 0
    print(
        f"{args.mass:g} kg, {args.trials} random variants (seed {args.seed}, "
        f"{'ranges ' + args.ranges if args.ranges else 'default ranges'}), at most "
        f"{args.max_time:g} s a drive; {wall_s:.0f} s on {args.workers} workers"
    )
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
