"""Evaluation throughput: evogait's evaluator vs a bare mujoco.rollout and a DEAP-style loop.

Two workloads, each a population of the original gait and mutated copies of it (as the
GA's generation 0), 5 gait cycles each (the thesis' evaluation):
  light: the 0.58 kg model, on which most candidates walk;
  heavy: the 1.7 kg model, on which many fall (evogait stops simulating them).
For each it prints, from one run on the same gaits, evaluations/s and simulated physics
steps/s of
  evogait: the threads backend (mujoco.rollout in chunks, early stop at a fall, metrics);
  bare:    one mujoco.rollout call with the same controls and thread count (no metrics);
  deap:    multiprocessing.Pool.map over genomes, each a Python loop of mj_step,
  evogait --backend processes: the same evaluator in a process pool,
and the ratios evogait/bare and evogait/deap, plus the projected wall time of the full
thesis experiment (population 100, 1000 generations, 5 cycles, 10 elites not
re-evaluated) on this machine, from the light workload's faster evogait backend (the
thesis' first stages walk). Medians of --repeats.

Run: python benchmarks/eval_throughput.py [--population 20] [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from evogait.evaluate import EvalSpec, make_evaluator
from evogait.evolve import ga
from evogait.evolve.config import parse_config
from evogait.evolve.problem import TickMatrix, run_eval_spec
from evogait.gait import original_gait
from evogait.robot.actuators import ctrl_of
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import initial_states
from evogait.sim.servo import GoalSchedule

THESIS_EVALS = 100 + 999 * 90  # generation 0, then 90 new children per generation


def population(size: int, heavy: bool, seed: int = 0) -> tuple[EvalSpec, np.ndarray]:
    """The GA's generation 0 (constrained mutation of the original at 20 % of genes); for
    the heavy workload bolder copies (group mutation, 20 ticks, half the genes), of
    which most fall on the 1.7 kg robot."""
    search = {"population_size": max(size, 2), "num_elites": 1, "tournament_size": 2}
    if heavy:
        search.update(mutation="group", mutation_sigma=20.0, init={"mutation_rate": 0.5})
    cfg = parse_config({"search": search})
    problem = TickMatrix(original_gait(), cfg.search.num_timestamps)
    base = problem.encode(problem.template)
    genomes = ga.initial_population(np.random.default_rng(seed), cfg.search, base)[:size]
    return run_eval_spec(cfg, problem), genomes


def controls(spec: EvalSpec, genomes: np.ndarray, mass_kg: float):
    """What the simulator commands: settle pose, then 5 cycles (moving speed 0 = goal), as
    the servo's goal chain sends it (control period, ticks, latency), made before timing."""
    sc = spec.scenario(mass_kg)
    model = build_model(sc.robot)
    dt = model.opt.timestep
    gaits = spec.gaits(genomes)
    settle = int(round(sc.settle_s / dt))
    n = settle + int(round(sc.num_cycles * gaits[0].period_s / dt)) + 1
    t = (np.arange(n) - settle) * dt
    end = sc.num_cycles * gaits[0].period_s
    goals = [GoalSchedule(g, sc.robot, -settle * dt, end).goals(t) for g in gaits]
    ctrl = ctrl_of(np.stack(goals))
    return model, gaits, ctrl


def bench_evogait(spec, genomes, mass_kg, workers, backend="threads"):
    with make_evaluator(backend, workers) as evaluate:
        evaluate(spec, genomes[:1], mass_kg)  # compile the model, start the pool
        t0 = time.perf_counter()
        fitness, metrics = evaluate(spec, genomes, mass_kg)
        wall = time.perf_counter() - t0
    steps = sum(m["sim_steps"] for m in metrics)
    return wall, steps, int(sum(m["fell"] for m in metrics))


def bench_bare(spec, genomes, mass_kg, workers):
    model, gaits, ctrl = controls(spec, genomes, mass_kg)
    state0 = initial_states(model, gaits)
    datas = [mujoco.MjData(model) for _ in range(workers)]
    with mj_rollout.Rollout(nthread=workers if workers > 1 else 0) as pool:
        t0 = time.perf_counter()
        pool.rollout(model, datas, state0, ctrl)
        wall = time.perf_counter() - t0
    return wall, ctrl.shape[0] * ctrl.shape[1]


_W: dict = {}


def _deap_init(mass_kg: float, sim_dt: float) -> None:
    _W["model"] = build_model(RobotParams(mass_kg=mass_kg, sim_dt=sim_dt))
    _W["data"] = mujoco.MjData(_W["model"])


def _deap_eval(args) -> float:
    """What a user writes without evogait: reset, loop mj_step, read P, score dx - |dy|."""
    qpos0, ctrl = args
    m, d = _W["model"], _W["data"]
    mujoco.mj_resetData(m, d)
    d.qpos[:] = qpos0
    mujoco.mj_forward(m, d)
    p = d.site("p")
    start = p.xpos.copy()
    for k in range(ctrl.shape[0]):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
    return float(p.xpos[0] - start[0] - abs(p.xpos[1] - start[1]))


def bench_deap(spec, genomes, mass_kg, workers):
    model, gaits, ctrl = controls(spec, genomes, mass_kg)
    qpos = initial_states(model, gaits)[:, 1 : 1 + model.nq]
    jobs = [(qpos[i], ctrl[i]) for i in range(len(gaits))]
    with mp.get_context("spawn").Pool(
        workers, initializer=_deap_init, initargs=(mass_kg, spec.sim_dt)
    ) as pool:
        pool.map(_deap_eval, jobs[:workers])  # warm up: import and compile in each worker
        t0 = time.perf_counter()
        pool.map(_deap_eval, jobs, chunksize=1)
        wall = time.perf_counter() - t0
    return wall, ctrl.shape[0] * ctrl.shape[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    n = args.population
    out: dict = {"population": n, "workers": args.workers}
    for name, mass in (("light", 0.58), ("heavy", 1.7)):
        spec, genomes = population(n, heavy=name == "heavy")
        out["sim_dt_s"], out["cycles"] = spec.sim_dt, spec.num_cycles
        runs = {"evogait": [], "bare": [], "deap": [], "evogait_processes": []}
        for _ in range(args.repeats):
            wall, steps, fell = bench_evogait(spec, genomes, mass, args.workers)
            runs["evogait"].append((wall, steps))
            wall, steps, _ = bench_evogait(spec, genomes, mass, args.workers, "processes")
            runs["evogait_processes"].append((wall, steps))
            runs["bare"].append(bench_bare(spec, genomes, mass, args.workers))
            runs["deap"].append(bench_deap(spec, genomes, mass, args.workers))
        res = {"mass_kg": mass, "num_fell": fell}
        for key, vals in runs.items():
            wall = statistics.median(w for w, _ in vals)
            steps = statistics.median(s for _, s in vals)
            res[f"{key}_evals_per_s"] = n / wall
            res[f"{key}_steps_per_s"] = steps / wall
        res["ratio_vs_bare"] = res["evogait_evals_per_s"] / res["bare_evals_per_s"]
        res["ratio_vs_deap"] = res["evogait_evals_per_s"] / res["deap_evals_per_s"]
        res["processes_ratio_vs_deap"] = (
            res["evogait_processes_evals_per_s"] / res["deap_evals_per_s"]
        )
        out[name] = res
        if not args.json:
            print(
                f"{name:5s} ({mass} kg, {fell}/{n} fell): evogait {res['evogait_evals_per_s']:.2f}"
                f" evals/s ({res['evogait_steps_per_s']:,.0f} steps/s) | bare rollout "
                f"{res['bare_evals_per_s']:.2f} -> x{res['ratio_vs_bare']:.2f} | DEAP-style "
                f"{res['deap_evals_per_s']:.2f} -> x{res['ratio_vs_deap']:.2f} | evogait "
                f"--backend processes {res['evogait_processes_evals_per_s']:.2f} -> "
                f"x{res['processes_ratio_vs_deap']:.2f} of DEAP-style",
                flush=True,
            )
    best_rate = max(
        out["light"]["evogait_evals_per_s"], out["light"]["evogait_processes_evals_per_s"]
    )
    hours = THESIS_EVALS / best_rate / 3600
    out["thesis_experiment_evals"] = THESIS_EVALS
    out["thesis_experiment_projected_h"] = hours
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"full thesis experiment (100 x 1000 generations, 5 cycles, {THESIS_EVALS} "
            f"evaluations) projected at {hours:.2f} h on this machine (the thesis: 15 h for "
            f"500 generations on a lab of PCs)"
        )


if __name__ == "__main__":
    main()
