"""The whole "your robot" path on robots drawn from the field ranges: calibrate,
identify per servo, adapt `fast`, compensate; then 100 trials of each gait on that robot.

Each robot r (``--robots``, default 0-4) is one draw of the ``field`` ranges
(experiments/ranges/field.toml) with seed (r, 0, 0): its mass, strength, inertia,
friction, stiffness, backlash, torso centre of mass and every servo's own dead time,
stiffness, dead band, punch and zero; the floor, battery, start pose and goal noise at
their nominal values (those vary from trial to trial, below). On that robot, in order:

  calibrate   ``identify.synthetic.servo_test_recording`` of all 18 servos: the rows
              ``evogait calibrate`` sends, a read every 2.5 ms, +-1 tick noise, whole
              ticks, at the compliance slope the robot's gaits play at (the field draws
              16, 32 or 64: ``calibrate --slopes S``)
  identify    ``identify_per_servo`` (as ``evogait identify --per-servo``) -> robot.toml
  adapt       ``evogait adapt fast --robot robot.toml --mass M --generations G`` (the
              robot's mass as an owner weighs it; compensation on)
  compensate  ``adapt.deadtime.compensate(fast, identified robot)``
  trials      the trials step below, whose chosen candidate is the last row

then, on the TRUE robot with only the residual variation (``adapt.ranges.
residual_ranges``: floor friction and tilt, battery, start pose, goal noise), ``--trials``
trials of ``--duration`` s (seed 1000 + r, the same trials for every gait) of: the stock
Robotis walk as an owner plays it (RoboPlus pages 36-39 of the stock motion file,
imported with the default calibration), ``fast``, ``fast`` compensated, and ``fast``
adapted and compensated. The bar for the last, on every robot: it passes the walk check
(on the robot's nominal rollout), survives >= 95 %, walks a median speed >= 1.3x the
stock walk's on the same trials (aim 1.5x) and a p10 not below the stock walk's.

Identification accuracy: per servo, |dead time error| <= 3 ms, |stiffness ratio - 1| <=
10 % (the effective stiffness beyond the dead band at slope 32), |dead band error| <= 0.5
tick; the share of servos within each bar, per robot.

The trials step: the adaptation's candidate set; each candidate's true speed is its
mean over ``--true-trials`` residual trials of 10 s on the true robot; the choice
(``adapt.choose``) plays one residual trial per pick (a new variant each time) as the
measured speed; reported: the trials until the chosen gait's true speed is >= 0.9 of the
best candidate's, and where the stop rule stopped.

Every stage writes into OUT/robot_<r>/ and is skipped when its result is there (a rerun
goes on where the last stopped). Run:
  python benchmarks/your_robot.py --out runs/your_robot [--robots 0,1,2,3,4]
      [--generations 72] [--trials 100] [--duration 20] [--workers 2] [--plot FILE.png]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

STOCK = "tests/data/stock_typea/typea_loops.mtn:36-39"
RESIDUAL_NOMINAL = {
    "floor_friction": 0.8,
    "floor_pitch_rad": 0.0,
    "floor_roll_rad": 0.0,
    "supply_voltage_v": 11.1,
    "init_pose_noise_rad": 0.0,
    "goal_noise_rad": 0.0,
}
"""The per-trial parameters at the robot's own (nominal) values: they vary per trial."""
BARS = {"dead_time_s": 0.003, "stiffness_rel": 0.10, "dead_band_ticks": 0.5}


def _sibling(name: str):  # noqa: ANN202 - a module
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        f"_bench_{name}", Path(__file__).with_name(f"{name}.py")
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def true_robot(r: int):  # noqa: ANN201 - RobotParams
    """Robot r: one draw of the field ranges, the per-trial parameters nominal."""
    from evogait.robot.params import RobotParams
    from evogait.robust.config import resolve_ranges
    from evogait.robust.sampler import apply, draws

    values = draws((r, 0, 0), 1, resolve_ranges("field"))[0]
    values.update(RESIDUAL_NOMINAL)
    return apply(RobotParams(), values)


def log(text: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {text}", file=sys.stderr, flush=True)


def calibrate(truth, folder: Path, r: int, servos: list[int] | None = None) -> list:  # noqa: ANN001
    from evogait.identify.synthetic import servo_test_recording
    from evogait.recording import load_recording, save_recording
    from evogait.sim.rollout import Simulator

    folder.mkdir(parents=True, exist_ok=True)
    ids = servos or truth.spec.servo_ids
    paths = [folder / f"servo_{i:02d}.json" for i in ids]
    if not all(p.exists() for p in paths):
        rng = np.random.default_rng([r, 7])
        with Simulator(1) as sim:
            slopes = (truth.servo.compliance_slope,)  # the slope its gaits play at
            for sid, path in zip(ids, paths, strict=True):
                rec = servo_test_recording(rng, truth, sid, slopes=slopes, sim=sim)
                save_recording(rec, path)
    return [load_recording(p) for p in paths]


def identify(recs, truth, out: Path, r: int, args) -> tuple[Path, dict]:  # noqa: ANN001
    from evogait.identify.per_servo import identify_per_servo
    from evogait.identify.robotfile import per_servo_robot_file
    from evogait.robot.file import save_robot_file

    path, info = out / "robot.toml", out / "identify.json"
    if path.exists() and info.exists():
        return path, json.loads(info.read_text())
    t0 = time.perf_counter()
    budget = {} if args.identify_evals is None else {
        "max_evals": args.identify_evals, "lm_iterations": 1, "joint_iterations": 1
    }  # fmt: skip
    fit = identify_per_servo(recs, seed=r, num_threads=args.workers, progress_fn=None, **budget)
    wall = time.perf_counter() - t0
    made_by = {"command": f"benchmarks/your_robot.py: robot {r}", "recordings": "calibration/"}
    save_robot_file(per_servo_robot_file(fit, made_by), path)
    sv, fv = truth.servo, fit.params.servo
    rows = []
    for sid in sorted(fit.servos):
        f = fit.servos[sid]
        rows.append(
            {
                "servo": sid,
                "dead_time_err_s": fv.latency_of(sid) - sv.latency_of(sid),
                "dead_time_sd_s": f.sd["latency_s"],
                "stiffness_ratio": fv.kp_of(sid) / sv.kp_of(sid),
                "dead_band_err_ticks": fv.margin_ticks_of(sid) - sv.margin_ticks_of(sid),
                "dead_band_sd_ticks": f.sd["margin_ticks"],
                "punch_ratio": fv.punch_nm_of(sid) / max(sv.punch_nm_of(sid), 1e-9),
                "zero_err_ticks": fv.zero_offset_ticks_of(sid) - sv.zero_offset_ticks_of(sid),
                "error_after_ticks": f.error_after,
            }
        )
    doc = {
        "wall_s": wall,
        "error_before_ticks": fit.error_before,
        "error_after_ticks": fit.error_after,
        "replays": fit.evaluations,
        "servos": rows,
    }
    info.write_text(json.dumps(doc, indent=1) + "\n")
    return path, doc


def accuracy(doc: dict) -> dict:
    rows = doc["servos"]
    n = len(rows)
    ratios = [row["stiffness_ratio"] for row in rows]
    common = float(np.median(ratios))
    return {
        "stiffness_common": common,
        "stiffness_relative": sum(abs(x / common - 1) <= BARS["stiffness_rel"] for x in ratios) / n,
        "stiffness_relative_worst": max(abs(x / common - 1) for x in ratios),
        "dead_time": sum(abs(x["dead_time_err_s"]) <= BARS["dead_time_s"] for x in rows) / n,
        "stiffness": sum(abs(x - 1) <= BARS["stiffness_rel"] for x in ratios) / n,
        "dead_band": sum(abs(x["dead_band_err_ticks"]) <= BARS["dead_band_ticks"] for x in rows)
        / n,
        "dead_time_max_ms": 1e3 * max(abs(x["dead_time_err_s"]) for x in rows),
        "stiffness_worst": max(abs(x - 1) for x in ratios),
        "dead_band_max": max(abs(x["dead_band_err_ticks"]) for x in rows),
        # Servos whose error lies within 2 of its reported sds.
        "dead_time_in_2sd": sum(abs(x["dead_time_err_s"]) <= 2 * x["dead_time_sd_s"] for x in rows)
        / n,
        "dead_band_in_2sd": sum(
            abs(x["dead_band_err_ticks"]) <= 2 * x["dead_band_sd_ticks"] for x in rows
        )
        / n,
    }


def adapt(robot_file: Path, truth, out: Path, r: int, args) -> Path:  # noqa: ANN001
    folder = out / "adapt"
    if (folder / "adapted.json").exists() and (folder / "candidates" / "candidates.json").exists():
        return folder
    cmd = [
        sys.executable, "-m", "evogait.cli", "adapt", "fast", "--robot", str(robot_file),
        "--mass", f"{truth.mass_kg:.6f}", "--generations", str(args.generations),
        "--seed", str(r), "--out", str(folder), "--workers", str(args.workers),
        *args.adapt_args.split(),
    ]  # fmt: skip
    log("adapt: " + " ".join(cmd[2:]))
    wall = out / "adapt_wall_s.txt"  # a resumed adaptation's wall: the sum of its parts
    before = float(wall.read_text()) if wall.exists() else 0.0
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall.write_text(f"{before + time.perf_counter() - t0:.1f}\n")
    return folder


def evaluate(name: str, gait, truth, r: int, args, out: Path) -> dict:  # noqa: ANN001
    from evogait.adapt.ranges import residual_ranges
    from evogait.robust import robustness

    path = out / f"eval_{name}.json"
    if path.exists():
        return json.loads(path.read_text())
    cycles = max(1, round(args.duration / float(gait.period_s)))
    t0 = time.perf_counter()
    res = robustness(
        gait,
        args.trials,
        truth,
        residual_ranges(truth),
        1000 + r,
        num_cycles=cycles,
        sensitivity_steps=0,
        num_workers=args.workers,
    )
    row = {
        "gait": name,
        "trials": res["trials"],
        "survived": res["survived"],
        "speed_median_m_s": res["speed_m_s"]["median"],
        "speed_p10_m_s": res["speed_m_s"]["p10"],
        "heading_median_deg": res["heading_change_deg"]["median"],
        "walk_nominal": res["walk"]["nominal"]["walk_passes"],
        "walk_pass_rate": res["walk"]["pass_rate"],
        "airborne_median": res["walk"]["airborne_share"]["median"],
        "nominal_speed_m_s": res["nominal"]["speed_m_s"],
        "wall_s": time.perf_counter() - t0,
    }
    path.write_text(json.dumps(row, indent=1) + "\n")
    return row


def trials_step(folder: Path, truth, r: int, args, out: Path) -> dict:  # noqa: ANN001
    """The candidates' true speeds and the trials the choice takes (module docstring)."""
    from evogait.adapt.candidates import read_candidates
    from evogait.adapt.choose import choose
    from evogait.adapt.ranges import residual_ranges
    from evogait.robust.robustness import outcome
    from evogait.robust.sampler import apply, draws

    path = out / "trials_step.json"
    if path.exists():
        return json.loads(path.read_text())
    cs = read_candidates(folder / "candidates")
    ranges = residual_ranges(truth)
    n_true = args.true_trials
    variants = [apply(truth, v) for v in draws((2000 + r, 0, 0), n_true + 10, ranges)]

    def speed(gait, robot) -> float:  # noqa: ANN001
        o = outcome(gait, robot, max(1, round(10.0 / float(gait.period_s))))
        return float(o["speed_m_s"]) if o["survived"] else 0.0

    true = [float(np.mean([speed(c.gait, v) for v in variants[:n_true]])) for c in cs.candidates]
    best_true = max(true)
    prior = [c.sim_speed_m_s for c in cs.candidates]
    desc = [c.descriptor for c in cs.candidates]
    tried: dict[int, float] = {}
    picks, reached_at, stop = [], None, None
    for k in range(10):
        choice = choose(prior, desc, tried)
        if choice.index is None:
            stop = choice.reason
            break
        measured = speed(cs.candidates[choice.index].gait, variants[n_true + k])
        tried[choice.index] = measured
        picks.append({"candidate": choice.index, "measured_m_s": measured})
        chosen = max(tried, key=tried.get)
        if reached_at is None and true[chosen] >= 0.9 * best_true:
            reached_at = k + 1
    doc = {
        "candidates": len(true),
        "true_speeds_m_s": true,
        "prior_speeds_m_s": prior,
        "picks": picks,
        "chosen": max(tried, key=tried.get) if tried else None,
        "trials_until_0.9_of_best": reached_at,
        "stopped": stop or "10 trials",
    }
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return doc


def one_robot(r: int, args) -> dict:  # noqa: ANN001
    from evogait.adapt.deadtime import compensate
    from evogait.gait import load_gait
    from evogait.gait.file import load_gait_file
    from evogait.robot.file import load_robot_file

    out = Path(args.out) / f"robot_{r}"
    out.mkdir(parents=True, exist_ok=True)
    truth = true_robot(r)
    log(f"robot {r}: mass {truth.mass_kg:.3f} kg; calibrate")
    servos = [int(x) for x in args.servos.split(",")] if args.servos else None
    recs = calibrate(truth, out / "calibration", r, servos)
    log(f"robot {r}: identify")
    robot_file, ident = identify(recs, truth, out, r, args)
    identified = load_robot_file(robot_file).params(truth.mass_kg)
    folder = adapt(robot_file, truth, out, r, args)
    fast = load_gait("fast")
    stock = _sibling("robustness").load_any(STOCK)
    gaits = {
        "stock": stock,
        "stock compensated": compensate(stock, identified)[0],
        "fast": fast,
        "fast compensated": compensate(fast, identified)[0],
        "fast adapted+comp": load_gait_file(folder / "adapted.json"),
    }
    rows = []
    for name, gait in gaits.items():
        log(f"robot {r}: {args.trials} trials of {name}")
        rows.append(evaluate(name.replace(" ", "_").replace("+", "_"), gait, truth, r, args, out))
        rows[-1]["gait"] = name
    log(f"robot {r}: trials step")
    step = trials_step(folder, truth, r, args, out)
    if step["chosen"] is not None:  # what the owner ends with: the trials' choice
        from evogait.adapt.candidates import read_candidates

        chosen = read_candidates(folder / "candidates").candidates[step["chosen"]].gait
        log(f"robot {r}: {args.trials} trials of the trials' choice")
        rows.append(evaluate("trials_choice", chosen, truth, r, args, out))
        rows[-1]["gait"] = "trials' choice"
    wall = out / "adapt_wall_s.txt"
    return {
        "robot": r,
        "mass_kg": truth.mass_kg,
        "identify": {k: v for k, v in ident.items() if k != "servos"},
        "accuracy": accuracy(ident),
        "adapt_wall_s": float(wall.read_text()) if wall.exists() else None,
        "rows": rows,
        "trials_step": step,
    }


def verdict(rows: list[dict]) -> dict:
    stock = next(x for x in rows if x["gait"] == "stock")
    last = next(x for x in rows if x["gait"] == "fast adapted+comp")
    ratio = last["speed_median_m_s"] / stock["speed_median_m_s"]
    return {
        "walk": bool(last["walk_nominal"]),
        "survival": last["survived"] / last["trials"] >= 0.95,
        "median_1.3x": ratio >= 1.3,
        "p10": last["speed_p10_m_s"] >= stock["speed_p10_m_s"],
        "ratio": ratio,
    }


def table(results: list[dict]) -> str:
    lines = []
    for res in results:
        stock = next(x for x in res["rows"] if x["gait"] == "stock")
        lines.append(f"robot {res['robot']} ({res['mass_kg']:.2f} kg)")
        lines.append(
            f"  {'gait':<18} survived  median cm/s  p10 cm/s  x stock  walk (nominal, trials)"
        )
        for x in res["rows"]:
            lines.append(
                f"  {x['gait']:<18} {x['survived']:>4}/{x['trials']:<4} "
                f"{100 * x['speed_median_m_s']:>10.1f} {100 * x['speed_p10_m_s']:>9.1f} "
                f"{x['speed_median_m_s'] / stock['speed_median_m_s']:>7.2f}x  "
                f"{'pass' if x['walk_nominal'] else 'FAIL'}, {x['walk_pass_rate']:.0%}"
            )
        v = verdict(res["rows"])
        ok = all(v[k] for k in ("walk", "survival", "median_1.3x", "p10"))
        lines.append(
            f"  bar: walk {v['walk']}, survival {v['survival']}, median {v['ratio']:.2f}x "
            f"(>= 1.3: {v['median_1.3x']}), p10 >= stock's {v['p10']} -> "
            f"{'MET' if ok else 'NOT MET'}"
        )
    lines.append("")
    lines.append(
        "identification (share of the servos within the bar; worst error)   "
        "dead time <= 3 ms    stiffness <= 10 % (relative to the robot's common factor)"
        "    dead band <= 0.5 tick   error ticks RMS"
    )
    for res in results:
        a, i = res["accuracy"], res["identify"]
        lines.append(
            f"  robot {res['robot']}  {a['dead_time']:>6.0%} ({a['dead_time_max_ms']:.1f} ms)"
            f"      {a['stiffness']:>6.0%} ({100 * a['stiffness_worst']:.0f} %; relative "
            f"{a['stiffness_relative']:.0%}, {100 * a['stiffness_relative_worst']:.0f} %, "
            f"common x{a['stiffness_common']:.2f})"
            f"        {a['dead_band']:>6.0%} ({a['dead_band_max']:.2f})"
            f"        {i['error_before_ticks']:.2f} -> {i['error_after_ticks']:.2f}"
            f"  ({i['wall_s']:.0f} s; errors within 2 sd: dead time "
            f"{a['dead_time_in_2sd']:.0%}, dead band {a['dead_band_in_2sd']:.0%})"
        )
    lines.append("")
    lines.append("trials step: trials until the chosen gait's true speed >= 0.9 of the best's")
    for res in results:
        t = res["trials_step"]
        lines.append(
            f"  robot {res['robot']}: {t['trials_until_0.9_of_best']} of {len(t['picks'])} "
            f"trials ({t['candidates']} candidates; stopped: {t['stopped']}); best true "
            f"{100 * max(t['true_speeds_m_s']):.1f} cm/s"
        )
    return "\n".join(lines)


def plot(results: list[dict], path: Path) -> Path:
    """Per robot, each gait's median speed (bar) and p10 (tick), the bar's 1.3x the stock
    walk's median marked, and above a bar its survival below 95 % and a failed walk check."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [x["gait"] for x in results[0]["rows"]]
    colours = ["#9e9e9e", "#cfcfcf", "#5b8cc9", "#9fc0e8", "#d9822b", "#6a9f4a"]
    fig, ax = plt.subplots(figsize=(9, 4.2))
    width = 0.8 / len(names)
    for k, name in enumerate(names):
        xs, med, p10 = [], [], []
        for i, res in enumerate(results):
            row = next(x for x in res["rows"] if x["gait"] == name)
            xs.append(i + (k - (len(names) - 1) / 2) * width)
            med.append(100 * row["speed_median_m_s"])
            p10.append(100 * row["speed_p10_m_s"])
        ax.bar(xs, med, width * 0.95, color=colours[k % len(colours)], label=name)
        ax.plot(xs, p10, "_", color="black", markersize=9, markeredgewidth=2)
        for x, m, res in zip(xs, med, results, strict=True):  # what the bar also asks
            row = next(r for r in res["rows"] if r["gait"] == name)
            marks = [] if row["walk_nominal"] else ["walk x"]
            if row["survived"] < 0.95 * row["trials"]:
                marks.append(f"{100 * row['survived'] / row['trials']:.0f}%")
            if marks:
                ax.text(x, max(m, 0) + 0.3, "\n".join(marks), ha="center", va="bottom",
                        fontsize=6.5, color="#b00020")  # fmt: skip
    for i, res in enumerate(results):
        stock = next(x for x in res["rows"] if x["gait"] == "stock")
        ax.hlines(130 * stock["speed_median_m_s"], i - 0.45, i + 0.45, colors="#d9822b",
                  linestyles="dashed", linewidth=1)  # fmt: skip
    ax.set_xticks(range(len(results)), [f"robot {r['robot']}" for r in results])
    ax.set_ylabel("forward speed, cm/s")
    ax.set_title("100 trials on each robot: median (bar), 10th percentile (tick); dashed: "
                 "1.3x the stock walk\nin red above a bar: survival below 95 %, the walk "
                 "check failed (walk x)", fontsize=9)  # fmt: skip
    ax.legend(fontsize=8, ncol=6, loc="upper center", bbox_to_anchor=(0.5, -0.1))
    ax.axhline(0, color="black", linewidth=0.6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--robots", default="0,1,2,3,4")
    ap.add_argument("--generations", type=int, default=72)
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--true-trials", type=int, default=10)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    ap.add_argument(
        "--identify-evals", type=int, help="A small identification (smoke tests): this many "
        "CMA-ES evaluations, 2 refinements, no shared fit (default: identify's own budget)."
    )  # fmt: skip
    ap.add_argument("--servos", help="Calibrate only these servo IDs (smoke tests; default all).")
    ap.add_argument("--adapt-args", default="", help="More `evogait adapt` flags (smoke tests).")
    ap.add_argument("--plot", help="Also draw the speeds per robot into this PNG.")
    args = ap.parse_args(argv)
    robots = [int(x) for x in args.robots.split(",")]
    results = [one_robot(r, args) for r in robots]
    (Path(args.out) / "summary.json").write_text(json.dumps(results, indent=1) + "\n")
    print(json.dumps(results, indent=1) if args.json else table(results))
    if args.plot:
        print(f"wrote {plot(results, Path(args.plot))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
