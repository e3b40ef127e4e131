"""Warp against the CPU backend: the correctness contract of the warp backend.

Float32 and another solver mean the warp backend cannot give the CPU backends' bits; what
it promises instead, on the same population:
  - the rank correlation (Spearman) of fitness with the CPU backend is >= 0.95 at both
    masses of the curriculum (0.58 and 1.7 kg);
  - fall decisions agree on >= 95 % of candidates;
  - the same batch on the same device gives the same bits every time (run twice here).
The population is the GA's generation 0 of the original gait, half gentle copies
(constrained mutation, most walk) and half bold ones (group mutation, many fall at
1.7 kg), as ``eval_throughput.py`` makes them; ``--cycles`` gait cycles each (the
thesis: 5). With ``--trials K`` it also checks robust evaluation: the K variants of every
candidate in one batch, their per-rollout fitness against the CPU backend's (falls: the
number per candidate, as robust metrics keep only each candidate's fall rate).

Prints one line per mass (and one for the robust check), then PASS or FAIL; exit status
1 on FAIL. ``--json`` prints the numbers as one object. ``--noise-floor`` instead
compares the CPU backend with itself on a floor friction changed by 1e-4: what chaos
alone does to the same figures.

Run: python benchmarks/warp_agreement.py [--population 64] [--cycles 5 | --duration S] [--trials 4]
     [--device cpu|cuda:0] [--workers 2] [--noise-floor] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np
from eval_throughput import population, robust_spec
from scipy.stats import spearmanr

from evogait.evaluate import make_evaluator
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator

SPEARMAN_MIN = 0.95
FALLS_MIN = 0.95


def candidates(size: int) -> tuple:
    """(spec, genomes): half gentle, half bold generation-0 copies of the original."""
    spec, gentle = population(size - size // 2, heavy=False, seed=0)
    _, bold = population(size // 2, heavy=True, seed=1)
    return spec, np.concatenate([gentle, bold])


def compare(cpu: tuple, warp: tuple, again: tuple, key: str = "fitness") -> dict:
    """Agreement of one population's CPU and warp results (and warp with itself)."""
    (f_cpu, m_cpu), (f_warp, m_warp) = cpu, warp
    if key == "trial_fitness":  # every rollout of every candidate
        f_cpu = np.array([m[key] for m in m_cpu], dtype=float).ravel()
        f_warp = np.array([m[key] for m in m_warp], dtype=float).ravel()
    fell_cpu = np.array([m["fell"] for m in m_cpu])
    fell_warp = np.array([m["fell"] for m in m_warp])
    agree = float(np.mean(fell_cpu == fell_warp))
    if key == "trial_fitness":  # falls per candidate (a variant's own fall is not kept)
        k = len(m_cpu[0][key])
        fell_cpu = np.array([round(m["fall_rate"] * k) for m in m_cpu])
        fell_warp = np.array([round(m["fall_rate"] * k) for m in m_warp])
        agree = 1.0 - float(np.abs(fell_cpu - fell_warp).sum()) / (len(m_cpu) * k)
    finite = np.isfinite(f_cpu) & np.isfinite(f_warp)
    diff = np.abs(f_cpu - f_warp)[finite]
    return {
        "n": len(f_cpu),
        "spearman": float(spearmanr(f_cpu, f_warp).statistic),
        "falls_agree": agree,
        "fell_cpu": int(fell_cpu.sum()),
        "fell_warp": int(fell_warp.sum()),
        "unstable_cpu": int(sum(m["unstable"] for m in m_cpu)),
        "unstable_warp": int(sum(m["unstable"] for m in m_warp)),
        "median_abs_diff": float(np.median(diff)) if diff.size else None,
        "max_abs_diff": float(diff.max()) if diff.size else None,
        "deterministic": bool(
            np.array_equal(warp[0], again[0], equal_nan=True) and warp[1] == again[1]
        ),
    }


def cpu_noise_floor(spec, genomes, mass_kg: float, workers: int) -> dict:
    """The CPU backend against itself with the floor friction changed by 1e-4 (relative):
    how much a physically meaningless change moves ranks and falls (the walk is chaotic).
    """
    gaits, sc = spec.gaits(genomes), spec.scenario(mass_kg)
    bumped = replace(sc, robot=replace(sc.robot, floor_friction=sc.robot.floor_friction * 1.0001))
    out = []
    with Simulator(workers) as sim:
        for scenario in (sc, bumped):
            scored = simulate_and_score(sim, gaits, scenario, spec.fitness, spec.num_timestamps)
            out.append((np.array([x.fitness for x in scored]), [x.metrics for x in scored]))
    row = compare(out[0], out[1], out[1])
    del row["deterministic"]
    return {"mass_kg": mass_kg, **row}


def measure(spec, genomes, mass_kg: float, device: str | None, workers: int, key="fitness"):
    with make_evaluator("threads", workers) as cpu:
        t0 = time.perf_counter()
        res_cpu = cpu(spec, genomes, mass_kg)
        cpu_s = time.perf_counter() - t0
    with make_evaluator("warp", 1, device=device) as warp:
        t0 = time.perf_counter()
        res_warp = warp(spec, genomes, mass_kg)
        warp_s = time.perf_counter() - t0
        res_again = warp(spec, genomes, mass_kg)
        dev = str(warp.sim.device)
    return {
        "mass_kg": mass_kg,
        **compare(res_cpu, res_warp, res_again, key),
        "cpu_s": cpu_s,
        "warp_s": warp_s,
        "device": dev,
    }


def passes(row: dict) -> bool:
    return (
        row["spearman"] >= SPEARMAN_MIN and row["falls_agree"] >= FALLS_MIN and row["deterministic"]
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=64)
    ap.add_argument("--cycles", type=int, default=5)
    ap.add_argument(
        "--duration", type=float, default=None, help="simulated s per rollout instead of cycles"
    )
    ap.add_argument("--trials", type=int, default=0, help="K variants for the robust check")
    ap.add_argument("--device", default=None, help="Warp device (default: the first GPU)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--noise-floor",
        action="store_true",
        help="only the CPU against itself with the friction changed by 1e-4 (no warp)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    spec, genomes = candidates(args.population)
    spec = replace(spec, num_cycles=args.cycles, duration_s=args.duration)
    rows = {}
    if args.noise_floor:
        for mass in (0.58, 1.7):
            rows[f"cpu_noise_floor_{mass}"] = r = cpu_noise_floor(spec, genomes, mass, args.workers)
            if not args.json:
                print(
                    f"{mass} kg, CPU vs CPU with friction x1.0001 ({r['n']} rollouts): Spearman "
                    f"{r['spearman']:.4f} | falls agree {r['falls_agree']:.1%} (fell "
                    f"{r['fell_cpu']}, {r['fell_warp']}) | |dF| median/max "
                    f"{r['median_abs_diff']:.4f}/{r['max_abs_diff']:.4f}",
                    flush=True,
                )
        if args.json:
            print(json.dumps({"population": args.population, "cycles": args.cycles, **rows}))
        return 0
    for mass in (0.58, 1.7):
        rows[f"nominal_{mass}"] = row = measure(spec, genomes, mass, args.device, args.workers)
        if not args.json:
            print(_line(f"{mass} kg", row), flush=True)
    if args.trials:
        robust = robust_spec(spec, args.trials)
        n = max(2, args.population // args.trials)  # as many worlds as the nominal batch
        row = measure(robust, genomes[:n], 1.7, args.device, args.workers, "trial_fitness")
        rows[f"robust_k{args.trials}_1.7"] = row
        if not args.json:
            print(_line(f"1.7 kg, {n} x {args.trials} variants", row), flush=True)
    ok = all(passes(r) for r in rows.values())
    if args.json:
        print(json.dumps({"population": args.population, "cycles": args.cycles, **rows,
                          "pass": ok}))  # fmt: skip
    else:
        print(f"contract (Spearman >= {SPEARMAN_MIN}, falls agree >= {FALLS_MIN:.0%}, "
              f"deterministic): {'PASS' if ok else 'FAIL'}")  # fmt: skip
    return 0 if ok else 1


def _line(what: str, r: dict) -> str:
    diff = (
        "n/a"
        if r["max_abs_diff"] is None
        else f"{r['median_abs_diff']:.4f}/{r['max_abs_diff']:.4f}"
    )
    return (
        f"{what} ({r['n']} rollouts, {r['device']}): Spearman {r['spearman']:.4f} | falls agree "
        f"{r['falls_agree']:.1%} (fell cpu {r['fell_cpu']}, warp {r['fell_warp']}) | unstable "
        f"cpu {r['unstable_cpu']}, warp {r['unstable_warp']} | |dF| median/max {diff} | "
        f"deterministic {r['deterministic']} | wall cpu {r['cpu_s']:.1f} s, "
        f"warp {r['warp_s']:.1f} s"
    )


if __name__ == "__main__":
    sys.exit(main())
