"""What the speed cap costs a gait: the same gait played faster, and the joint speed it needs.

A fast walk should make at least 15 cm/s on the nominal 1.7 kg robot over 30 s,
straight. Every evolved gait keeps to ``[search.period] speed_cap`` (by default
``DEFAULT_SPEED_CAP``, 400 AX-12 moving-speed units, 4.65 rad/s, the cap ``play`` and
``export`` send at most; the period gene stays ``ROUNDING`` below it), so that the robot
plays it as simulated; the built-in gaits were evolved within 300 units (3.49 rad/s). This script
takes one gait (default the built-in ``fast``) and plays it at its period times each
``--factors`` value: for each, the peak joint speed the table asks for (the fastest
joint's largest change per cycle over the period, as ``evolve.timebase`` measures it) in
rad/s and in moving-speed units, whether that is within the cap, and the 30 s rollout on
the nominal robot (dx, dy, heading change, speed, fall). With ``--trials N`` it also plays
each over N variants of ``--ranges`` (seed 0; default ``field``): survival, median and p10
speed. The simulated servos themselves are bounded by their no-load speed (5.7 rad/s at
11.1 V), not by the cap: the cap is a safety choice of the calibration.

Measured 2026-12-24 on a shared 2-core CPU (other jobs running), ``python
benchmarks/speed_cap.py --trials 16``: see docs/robustness.md, section "A fast walk on the
field ranges", for the table.

Run: python benchmarks/speed_cap.py [--gait fast] [--factors 1,0.9,0.85,0.8,0.75,0.7]
         [--duration 30] [--mass 1.7] [--trials 0] [--ranges field] [--json]
"""

from __future__ import annotations

import json
import math
import sys

from evogait.cli.common import OneLineArgumentParser, argparse_number
from evogait.errors import EvogaitError, InputError
from evogait.evolve.timebase import followable_period_s
from evogait.fitness import FitnessConfig
from evogait.gait import load_gait
from evogait.gait.base import MAX_PERIOD_S, MIN_PERIOD_S
from evogait.robot.params import RobotParams
from evogait.robust.config import resolve_ranges
from evogait.robust.robustness import robustness
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import DEFAULT_SPEED_CAP

UNIT_RAD_S = 0.111 * 2.0 * math.pi / 60.0
"""One AX-12 moving-speed unit: 0.111 rpm."""


def factors_of(text: str) -> list[float]:
    """``--factors``: comma-separated positive period multipliers."""
    out = []
    for item in text.split(","):
        try:
            f = float(item)
        except ValueError:
            raise InputError(f"--factors: not a number: {item!r}") from None
        if not (math.isfinite(f) and 0 < f <= 10):
            raise InputError(f"--factors: each must be in (0, 10], got {item!r}")
        out.append(f)
    return out


def measure(args) -> list[dict]:  # noqa: ANN001
    base_gait = load_gait(args.gait)
    base = RobotParams(mass_kg=args.mass, name=base_gait.robot)
    per_cycle = followable_period_s(base_gait, 1.0)  # rad per cycle of the fastest joint
    ranges = resolve_ranges(args.ranges) if args.trials else None
    rows = []
    for f in factors_of(args.factors):
        period = float(base_gait.period_s) * f
        if not MIN_PERIOD_S <= period <= MAX_PERIOD_S:
            raise InputError(f"--factors: {f:g} gives a period of {period:.3g} s, outside "
                               f"{MIN_PERIOD_S}..{MAX_PERIOD_S:g} s")  # fmt: skip
        gait = base_gait.with_period(period)
        cycles = max(1, round(args.duration / period))
        scenario = Scenario(robot=base, num_cycles=cycles)
        with Simulator(args.workers) as sim:
            (s,) = simulate_and_score(sim, [gait], scenario, FitnessConfig(distance="speed"))
        m = s.metrics
        peak = per_cycle / period
        row = {
            "factor": f, "period_s": period, "peak_rad_s": peak, "peak_units": peak / UNIT_RAD_S,
            "within_cap": peak / UNIT_RAD_S <= DEFAULT_SPEED_CAP, "duration_s": cycles * period,
            "dx_m": m["dx_m"], "dy_m": m["dy_m"], "heading_change_deg": m["heading_change_deg"],
            "speed_m_s": m["speed_m_s"], "fell": bool(m["fell"]),
        }  # fmt: skip
        if args.trials:
            r = robustness(gait, args.trials, base, ranges, 0, num_cycles=cycles,
                           sensitivity_steps=0, num_workers=args.workers)  # fmt: skip
            row.update(trials=args.trials, ranges=args.ranges, survived=r["survived"],
                       speed_median_m_s=r["speed_m_s"]["median"],
                       speed_p10_m_s=r["speed_m_s"]["p10"])  # fmt: skip
        rows.append(row)
        print(f"factor {f:g} done", file=sys.stderr, flush=True)
    return rows


def table(rows: list[dict]) -> str:
    head = "factor  period s  peak rad/s  units  cap  dx m    dy m    heading  speed m/s  fell"
    if "survived" in rows[0]:
        head += f"   {rows[0]['ranges']}: stood  median  p10 m/s"
    lines = [head]
    for r in rows:
        line = (f"{r['factor']:>6g}  {r['period_s']:>8.3f}  {r['peak_rad_s']:>10.2f}  "
                f"{r['peak_units']:>5.0f}  {'yes' if r['within_cap'] else 'no':>3}  "
                f"{r['dx_m']:+.3f}  {r['dy_m']:+.3f}  {r['heading_change_deg']:>+7.1f}  "
                f"{r['speed_m_s']:>+9.4f}  {'yes' if r['fell'] else 'no':>4}")  # fmt: skip
        if "survived" in r:
            line += (f"   {r['survived']:>4}/{r['trials']:<4}  {r['speed_median_m_s']:+.4f}  "
                     f"{r['speed_p10_m_s']:+.4f}")  # fmt: skip
        lines.append(line)
    return "\n".join(lines)


def main() -> int:
    ap = OneLineArgumentParser(prog="speed_cap.py", description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="fast", help="a built-in gait or a gait file")
    ap.add_argument("--factors", default="1,0.9,0.85,0.8,0.75,0.7", help="period multipliers")
    ap.add_argument("--duration", type=argparse_number(float, 0.1, 600), default=30.0)
    ap.add_argument("--mass", type=argparse_number(float, 0.1, 10), default=1.7)
    ap.add_argument("--trials", type=argparse_number(int, 0, 10_000), default=0)
    ap.add_argument("--ranges", default="field", help="default, field or a [randomise] file")
    ap.add_argument("--workers", type=argparse_number(int, 1, 64), default=2)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args()
    if args.ranges == "default":
        args.ranges = None
    try:
        rows = measure(args)
    except EvogaitError as exc:
        print(f"speed_cap.py: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(rows, allow_nan=False))
    else:
        print(f"{args.gait} at {args.mass:g} kg, {args.duration:g} s on the nominal robot; "
              f"units: AX-12 moving-speed units (cap {DEFAULT_SPEED_CAP})")  # fmt: skip
        print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
