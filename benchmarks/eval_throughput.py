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

--backend warp: the warp backend (a batch of MuJoCo Warp worlds on --device, default
Warp's choice: the first GPU, else its CPU device) against the threads backend, on the
same two workloads (batches of GA generation-0 genomes, tiled from several seeds past the
largest population), at each of --batch-sizes (default 64,256,1024,4096,8192) worlds:
  nominal: a batch of that many candidates;
  robust:  batch // K candidates on --trials K variants (default 8; the same worlds).
Each is timed after a warm-up call on one candidate (the first one compiles or loads the
Warp kernels; its time is reported apart). The threads backend's rate does not depend on
the batch, so it is measured once per workload on min(batch, --cpu-sample) candidates
(default 64; robust: --cpu-sample // K of them on the K variants). A table per workload
gives batch, warp evals/s and steps/s (physics steps simulated, as the metrics'
sim_steps: a fallen world's masked steps are not counted), CPU evals/s, the ratio, and
the robust rate in candidate-variant rollouts/s. The projected full thesis experiment
(THESIS_EVALS evaluations, light workload; K = 8: THESIS_EVALS x K rollouts) is given
for warp at its best batch of >= 100 candidates (robust: >= 100 x K worlds), for warp at
the thesis generation's own batch (100 candidates, 100 x K worlds; interpolated in
log(batch) between the measured sizes around it, else the nearest measured one), and for
the CPU threads backend measured in the same run. --cycles (default the spec's 5)
shortens every rollout for a quick check; projections are then for that many cycles
(--duration S: every rollout plays S simulated seconds instead, as ``duration_s``).
Warp's CPU device runs a few thousand world-steps/s (a note on stderr for big batches):
its numbers are no GPU speed.

Run: python benchmarks/eval_throughput.py --backend warp [--device cuda:0]
  [--batch-sizes 64,256,1024,4096,8192] [--cycles 5 | --duration S] [--trials 8] [--workers 2]
  [--cpu-sample 64] [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import statistics
import sys
import time
from dataclasses import replace

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from evogait.evaluate import EvalSpec, make_evaluator
from evogait.evolve import ga
from evogait.evolve.config import MAX_POPULATION_SIZE, parse_config
from evogait.evolve.problem import TickMatrix, run_eval_spec
from evogait.gait import original_gait
from evogait.robot.actuators import ctrl_of
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.robust.aggregate import RobustConfig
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


# --- --backend warp ------------------------------------------------------------------

THESIS_BATCH = 100
"""Candidates the thesis generation evaluates at once (100 in generation 0, 90 after)."""

LARGE_CPU_WORLDS = 1024
"""Above this many worlds Warp's CPU device takes very long (a note on stderr)."""


def batch_population(size: int, heavy: bool) -> tuple[EvalSpec, np.ndarray]:
    """``size`` GA generation-0 genomes: ``population`` in chunks of at most the largest
    population the config allows (seeds 0, 1, ...: each chunk starts with the original)."""
    spec, parts, seed = None, [], 0
    while sum(len(p) for p in parts) < size:
        left = size - sum(len(p) for p in parts)
        spec, genomes = population(min(left, MAX_POPULATION_SIZE), heavy, seed)
        parts.append(genomes)
        seed += 1
    assert spec is not None
    return spec, np.concatenate(parts)[:size]


def robust_spec(spec: EvalSpec, trials: int) -> EvalSpec:
    """``spec`` with robust evaluation on ``trials`` variants (as a run's generation gets
    them from ``run_eval_spec(cfg, problem, variant_key)``)."""
    robust = RobustConfig.model_validate(spec.robust.model_dump() | {"trials": trials})
    out = replace(spec, robust=robust, variant_key=(0, 0, 0))
    assert out.num_trials == trials, out.num_trials
    return out


def full_steps(spec: EvalSpec, genomes: np.ndarray, mass_kg: float) -> int:
    """Physics steps of one rollout that neither falls nor stops early (``controls``)."""
    sc, gait = spec.scenario(mass_kg), spec.gaits(genomes[:1])[0]
    dt = build_model(sc.robot).opt.timestep
    play_s = sc.num_cycles * gait.period_s if sc.duration_s is None else sc.duration_s
    return int(round(sc.settle_s / dt)) + int(round(play_s / dt)) + 1


def timed(evaluate, spec: EvalSpec, genomes: np.ndarray, mass_kg: float):
    """(wall s, physics steps simulated, rollouts that fell) of one evaluator call."""
    t0 = time.perf_counter()
    _, metrics = evaluate(spec, genomes, mass_kg)
    wall = time.perf_counter() - t0
    steps = sum(m["sim_steps"] for m in metrics)
    k = max(spec.num_trials, 1)
    fell = sum(round(m.get("fall_rate", m["fell"]) * k) for m in metrics)
    return wall, steps, int(fell)


def rates(runs: list[tuple[float, int, int]], candidates: int, trials: int = 0) -> dict:
    """Medians of ``runs`` as rates; evals_per_s counts candidate-variant rollouts."""
    rollouts = candidates * max(trials, 1)
    wall = statistics.median(w for w, _, _ in runs)
    steps = statistics.median(s for _, s, _ in runs)
    return {
        "candidates": candidates,
        "trials": trials,
        "rollouts": rollouts,
        "wall_s": wall,
        "sim_steps": steps,
        "num_fell": runs[-1][2],
        "evals_per_s": rollouts / wall,
        "steps_per_s": steps / wall,
    }


def bench_threads(spec, genomes, mass_kg, workers, repeats, trials=0) -> dict:
    """The threads backend on ``genomes`` (nominal, or on ``trials`` variants)."""
    if trials:
        spec = robust_spec(spec, trials)
    with make_evaluator("threads", workers) as evaluate:
        evaluate(spec, genomes[:1], mass_kg)  # compile the model, start the pool
        runs = [timed(evaluate, spec, genomes, mass_kg) for _ in range(repeats)]
    return rates(runs, len(genomes), trials)


def at_batch(rows: list[dict], target: int) -> dict | None:
    """Rollouts/s at ``target`` worlds from the measured rows: log-linear interpolation
    between the two measured batch sizes around it, else the nearest one."""
    pts = sorted((r["batch"], r["evals_per_s"]) for r in rows)
    if not pts:
        return None
    for (b0, r0), (b1, r1) in zip(pts, pts[1:], strict=False):
        if b0 < target < b1:
            f = math.log(target / b0) / math.log(b1 / b0)
            rate = r0 + f * (r1 - r0)
            return {
                "method": f"interpolated (log batch) between {b0} and {b1}",
                "evals_per_s": rate,
            }
    b, rate = min(pts, key=lambda p: abs(math.log(p[0] / target)))
    how = "measured" if b == target else "nearest measured batch size"
    return {"method": f"{how} {b}", "evals_per_s": rate}


def projection(rate: float | None, rollouts: int, **extra) -> dict | None:
    if rate is None:
        return None
    return {**extra, "evals_per_s": rate, "hours": rollouts / rate / 3600}


def project(rows: list[dict], cpu_rate: float, rollouts: int, min_batch: int) -> dict:
    """Hours for ``rollouts``: warp at its best batch (batches >= ``min_batch``; all when
    none is), warp at the thesis generation's batch (``min_batch``, ``at_batch``), and the
    CPU threads backend (its rate does not depend on the batch)."""
    big = [r for r in rows if r["batch"] >= min_batch] or rows
    best = thesis = None
    if big:
        top = max(big, key=lambda r: r["evals_per_s"])
        considered = [r["batch"] for r in big]
        best = projection(
            top["evals_per_s"], rollouts, batch=top["batch"], batches_considered=considered
        )
    at = at_batch(rows, min_batch)
    if at is not None:
        thesis = projection(at["evals_per_s"], rollouts, batch=min_batch, method=at["method"])
    return {
        "rollouts": rollouts,
        "min_batch": min_batch,
        "warp_best": best,
        "warp_thesis_batch": thesis,
        "cpu_threads": projection(cpu_rate, rollouts),
    }


def _h(p: dict | None) -> str:
    return "n/a" if p is None else f"{p['hours']:,.1f} h"


def _projection_line(p: dict) -> str:
    """One projection of ``project`` in words."""
    best, thesis = p["warp_best"], p["warp_thesis_batch"]
    text = f"{p['rollouts']} rollouts: warp at its best batch {_h(best)}"
    if best is not None:
        considered = best["batches_considered"]
        none_big = "" if considered[-1] >= p["min_batch"] else f"; none >= {p['min_batch']}"
        text += (
            f" (batch {best['batch']}, {best['evals_per_s']:.2f}/s, best of batches "
            f"{considered}{none_big})"
        )
    text += f" | warp at the thesis generation's {p['min_batch']} worlds {_h(thesis)}"
    if thesis is not None:
        text += f" ({thesis['method']}, {thesis['evals_per_s']:.2f}/s)"
    return text + f" | CPU threads {_h(p['cpu_threads'])}"


def main_warp(args: argparse.Namespace) -> None:
    """``--backend warp``: Warp batches against the threads backend, and projections."""
    sizes = sorted({int(s) for s in args.batch_sizes.split(",") if s.strip()})
    if not sizes or sizes[0] < 1:
        raise SystemExit(f"--batch-sizes: positive integers, not {args.batch_sizes!r}")
    k, say = args.trials, (lambda *a, **kw: None) if args.json else print
    if min(k, args.cpu_sample, args.repeats, args.workers) < 1:
        raise SystemExit("--trials, --cpu-sample, --repeats and --workers: at least 1")
    if args.cycles is not None and args.cycles < 1:
        raise SystemExit("--cycles: at least 1")
    if args.duration is not None and not (0.1 <= args.duration <= 3600):
        raise SystemExit("--duration: simulated seconds in 0.1..3600")
    if args.duration is not None and args.cycles is not None:
        raise SystemExit("--duration and --cycles: one or the other")
    out: dict = {
        "backend": "warp",
        "batch_sizes": sizes,
        "workers": args.workers,
        "cpu_sample": args.cpu_sample,
        "trials": k,
        "repeats": args.repeats,
    }
    with make_evaluator("warp", 1, device=args.device) as evaluate:
        device = evaluate.sim.device
        out["device"], out["device_name"] = str(device), device.name
        out["device_is_cpu"] = bool(device.is_cpu)
        gpu_note = " (CPU device: not a GPU speed)" if device.is_cpu else ""
        named = "" if device.name.lower() == str(device).lower() else f" ({device.name})"
        say(f"warp backend on device {device}{named}{gpu_note}", flush=True)
        if device.is_cpu and sizes[-1] > LARGE_CPU_WORLDS:
            print(
                f"note: Warp's CPU device runs ~3000-6000 world-steps/s; batches above "
                f"{LARGE_CPU_WORLDS} worlds (here up to {sizes[-1]}) take very long",
                file=sys.stderr,
                flush=True,
            )
        for name, mass in (("light", 0.58), ("heavy", 1.7)):
            spec, genomes = batch_population(sizes[-1], heavy=name == "heavy")
            if args.cycles is not None:
                spec = replace(spec, num_cycles=args.cycles)
            spec = replace(spec, duration_s=args.duration)
            out["sim_dt_s"], out["cycles"] = spec.sim_dt, spec.num_cycles
            out["duration_s"] = args.duration
            played = (
                f"{spec.num_cycles} cycles" if args.duration is None else f"{args.duration:g} s"
            )
            robust = robust_spec(spec, k)
            t0 = time.perf_counter()
            evaluate(spec, genomes[:1], mass)  # compile the kernels (first workload) and model
            warmup = time.perf_counter() - t0
            out.setdefault("compile_s", warmup)  # the process' first call: kernel compile/load
            ncpu = min(sizes[-1], args.cpu_sample)
            res: dict = {
                "mass_kg": mass,
                "warmup_s": warmup,
                "full_steps_per_eval": full_steps(spec, genomes, mass),
                "cpu": bench_threads(spec, genomes[:ncpu], mass, args.workers, args.repeats),
                "cpu_robust": bench_threads(
                    spec, genomes[: max(1, ncpu // k)], mass, args.workers, args.repeats, k
                ),
                "warp": [],
                "warp_robust": [],
            }
            cpu, cpu_k = res["cpu"]["evals_per_s"], res["cpu_robust"]["evals_per_s"]
            say(
                f"{name} ({mass} kg, {played}; warm-up call {warmup:.1f} s): "
                f"CPU threads ({args.workers} workers, {ncpu} candidates) {cpu:.2f} evals/s "
                f"({res['cpu']['steps_per_s']:,.0f} steps/s), K={k}: {cpu_k:.2f} rollouts/s",
                flush=True,
            )
            say(
                f"  {'batch':>6} | {'warp evals/s':>12} | {'warp steps/s':>12} | "
                f"{'CPU evals/s':>11} | {'warp/CPU':>8} | {f'warp K={k} rollouts/s':>20} | "
                f"{'warp/CPU':>8}",
                flush=True,
            )
            for b in sizes:
                runs = [timed(evaluate, spec, genomes[:b], mass) for _ in range(args.repeats)]
                row = {"batch": b, **rates(runs, b)}
                row["ratio_vs_cpu"] = row["evals_per_s"] / cpu
                res["warp"].append(row)
                line = (
                    f"  {b:>6} | {row['evals_per_s']:>12.2f} | {row['steps_per_s']:>12,.0f} | "
                    f"{cpu:>11.2f} | {row['ratio_vs_cpu']:>8.2f} | "
                )
                if b >= k:  # b // k candidates on k variants: b worlds
                    runs = [
                        timed(evaluate, robust, genomes[: b // k], mass)
                        for _ in range(args.repeats)
                    ]
                    rrow = {"batch": b // k * k, **rates(runs, b // k, k)}
                    rrow["ratio_vs_cpu"] = rrow["evals_per_s"] / cpu_k
                    res["warp_robust"].append(rrow)
                    line += f"{rrow['evals_per_s']:>20.2f} | {rrow['ratio_vs_cpu']:>8.2f}"
                else:
                    line += f"{'(batch < K)':>20} | {'':>8}"
                say(line, flush=True)
            out[name] = res
    light = out["light"]
    out["thesis_experiment_evals"] = THESIS_EVALS
    out["thesis_batch"] = THESIS_BATCH
    out["projection"] = {
        "workload": "light",
        "nominal": project(light["warp"], light["cpu"]["evals_per_s"], THESIS_EVALS, THESIS_BATCH),
        "robust": {
            "trials": k,
            **project(
                light["warp_robust"],
                light["cpu_robust"]["evals_per_s"],
                THESIS_EVALS * k,
                THESIS_BATCH * k,
            ),
        },
    }
    if args.json:
        print(json.dumps(out))
        return
    where = f"on {out['device']}{gpu_note}, CPU threads with {args.workers} workers on this machine"
    print(
        f"full thesis experiment ({THESIS_EVALS} evaluations, {played} each, light "
        f"workload) projected {where}:"
    )
    for label, proj in (
        ("nominal", out["projection"]["nominal"]),
        (f"K = {k}", out["projection"]["robust"]),
    ):
        print(f"  {label}: {_projection_line(proj)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--backend", choices=("threads", "warp"), default="threads")
    warp = ap.add_argument_group("--backend warp")
    warp.add_argument("--batch-sizes", default="64,256,1024,4096,8192")
    warp.add_argument("--device", default=None, help="Warp device; default: its choice")
    warp.add_argument("--cycles", type=int, default=None, help="default: the spec's 5")
    warp.add_argument(
        "--duration", type=float, default=None, help="simulated s per rollout instead of cycles"
    )
    warp.add_argument("--trials", type=int, default=8, help="K of the robust projection")
    warp.add_argument("--cpu-sample", type=int, default=64, help="candidates for CPU")
    args = ap.parse_args()
    if args.backend == "warp":
        main_warp(args)
        return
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
