"""The original gait on the simulated Type A at the thesis' masses: the model's reference table.

Plays the thesis' starting gait (``original``) for 5 cycles at 0.58, 1.3, 1.5 and 1.7 kg
on the nominal model and prints forward distance, drift, ABS, whether it fell, and the
thesis fitness F (eq. 4.2) and F - ABS (eq. 4.4). Re-run it whenever a physical default
changes and put the table before/after in the note.

``--ablation`` also plays it on the formula servo model, the one before the measured one
(kp = stall / slope, 12 V, no margin, punch, ticks, control period or latency) and then
adds the measured effects one at a time, to show what each changes.

Run: python benchmarks/original_gait.py [--masses 0.58,1.3,1.5,1.7] [--ablation] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

from evogait.fitness import FitnessConfig
from evogait.gait import original_gait
from evogait.robot.params import FORMULA_SERVO, ServoParams
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario

NEW = ServoParams()
STEPS = {
    "formula servo model": {},
    "+ measured stiffness": {"stiffness_scale": 1.0},
    "+ 11.1 V": {"supply_voltage_v": NEW.supply_voltage_v},
    "+ margin and punch": {"compliance_margin": NEW.compliance_margin, "punch": NEW.punch},
    "+ whole ticks": {"quantise_goals": True},
    "+ 24 ms control period": {"control_period_s": NEW.control_period_s},
    "+ latency (= now)": {"latency_s": NEW.latency_s},
}
"""Each step adds its effects to the ones above it."""


def table(masses: list[float], num_cycles: int = 5, servo: ServoParams | None = None) -> list[dict]:
    gait = original_gait()
    rows = []
    with Simulator() as sim:
        for mass in masses:
            sc = Scenario.for_robot(mass, num_cycles=num_cycles)
            if servo is not None:
                sc = replace(sc, robot=replace(sc.robot, servo=servo))
            (s,) = simulate_and_score(sim, [gait], sc, FitnessConfig())
            m = s.metrics
            abs_m = m["abs_m"]
            rows.append(
                {
                    "mass_kg": mass,
                    "dx_m": m["dx_m"],
                    "dy_m": m["dy_m"],
                    "abs_m": abs_m,
                    "fell": bool(m["fell"]),
                    "fitness": s.fitness,
                    "fitness_minus_abs": s.fitness - abs_m,
                }
            )
    return rows


HEADER = f"{'mass kg':>8} {'dx m':>8} {'dy m':>8} {'ABS m':>7} {'fell':>5} {'F':>8} {'F-ABS':>8}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--masses", default="0.58,1.3,1.5,1.7")
    ap.add_argument("--cycles", type=int, default=5)
    ap.add_argument("--ablation", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    masses = [float(x) for x in args.masses.split(",")]
    cases = {"now": None}
    if args.ablation:
        cases, servo = {}, FORMULA_SERVO
        for name, change in STEPS.items():
            servo = replace(servo, **change)
            cases[name] = servo
    results = {name: table(masses, args.cycles, servo) for name, servo in cases.items()}
    if args.json:
        print(json.dumps(results, indent=1))
        return
    for name, rows in results.items():
        print(f"-- {name}")
        print(
            f"{'mass kg':>8} {'dx m':>8} {'dy m':>8} {'ABS m':>7} {'fell':>5} {'F':>8} {'F-ABS':>8}"
        )
        for r in rows:
            print(
                f"{r['mass_kg']:8.2f} {r['dx_m']:8.3f} {r['dy_m']:8.3f} {r['abs_m']:7.3f} "
                f"{'yes' if r['fell'] else 'no':>5} {r['fitness']:8.3f} "
                f"{r['fitness_minus_abs']:8.3f}"
            )
    print(f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
