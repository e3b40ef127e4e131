"""The stock Robotis steering loops as a measured bar: speed, drift and turn over random robots.

Measured 2026-12-23 on a shared 2-core AMD EPYC (other jobs running; 551 s), MuJoCo 4.0.1,
evogait 0.1.0 at 8e67e09, with
``nice -n 10 python benchmarks/steering.py --gait fast=fast --bar fast=forward --json``
(the defaults: 100 trials, 30 s, 1.7 kg, seed 0, 2 workers, moving speed 0; the table is
this script's ``table`` of that JSON, as the run without ``--json`` prints it):

           nominal robot                      | 100 variants: survival, medians
gait                dx/t    dy/t heading   rate |   stood W. lo    dx/t    dy/t heading   rate
                     m/s     m/s     deg  deg/s |          95 %     m/s     m/s     deg  deg/s
forward    stood +0.0873 +0.0228   +24.1  +0.80 | 100/100 0.963 +0.0862 -0.0069    -3.5  -0.12
backward   stood -0.0921 +0.0122   -10.1  -0.34 | 100/100 0.963 -0.0898 +0.0313   -34.9  -1.16
turn-left  stood -0.0022 -0.0009 +1332.1 +44.40 | 100/100 0.963 -0.0008 -0.0007 +1406.5 +46.88
turn-right stood +0.0003 +0.0012 -1392.2 -46.41 | 100/100 0.963 -0.0000 +0.0002 -1437.4 -47.91
side-left  stood -0.0055 +0.0124   +87.3  +2.91 | 100/100 0.963 +0.0024 +0.0132   +40.7  +1.36
side-right stood +0.0007 -0.0024  -152.4  -5.08 | 100/100 0.963 -0.0023 -0.0052  -140.1  -4.67
fast       stood +0.1137 -0.0049    +4.9  +0.16 | 100/100 0.963 +0.1116 -0.0083    -1.8  -0.06
bar fast vs stock forward: PASS (median dx_speed_m_s +0.1116 vs +0.0862: ok; survival 100% >= 95%)

The bar a steering gait has to beat: backward -0.090 m/s, turns +46.9 / -47.9 deg/s
(medians), every stock loop 100/100. Neither stock sidestep meets the sidestep bar
(2 cm/s sideways, median |heading change| < 20 deg): side-left goes 1.3 cm/s left while
turning (median |heading| 42 deg), side-right 0.5 cm/s right while turning 140 deg. The
nominal numbers are those of fact sheet section 11 (8.7, 9.2 cm/s, +44, -46 deg/s, 1.2
cm/s turning 87 deg, 0.2 cm/s turning 152 deg).

Every stock loop of the Bioloid Premium Type A motion file (fact sheet section 11: forward
36-39, backward 48-51, turn left 60-63, turn right 72-75, sidestep left 84-87, sidestep
right 96-99) is imported as ``evogait import FILE.mtn --pages A-B`` does (linear
interpolation, the keyframes themselves as the time grid, the default calibration, each
page's compliance levels as the gait's slopes) and played for ``--duration`` simulated
seconds (default 30) at ``--mass`` (default 1.7 kg), as ``evogait simulate --duration``
plays a gait: moving speed 0 (``--moving-speed``; 0 = no limit, ``simulate``'s default),
so the servos follow the 24 ms whole-tick goals of the table, whose keyframes already
give the Robotis timing (0.08 s steps at speed rate 2.7: 0.83 s a loop). Each gait
plays on (a) the nominal robot and (b) ``--trials`` N random variants of the
``[randomise]`` ranges (the defaults, ``--ranges FILE`` or a named set such as
``--ranges field``), trial t drawn exactly as
``evogait robustness`` draws it (``robust.sampler.draws`` of key (seed, 0, 0), applied
with ``robust.sampler.apply``), so every gait meets the same N robots. A gait's own
compliance slopes override the drawn slope (``robust.config``), and the stock pages set
every servo's, so the compliance-slope range does not change the stock loops.

Per gait: survival (the fraction standing at the end, with its Wilson 95 % lower bound,
``robust.stats.wilson_interval``) and the medians over the N variants (fallen ones
included, each measured up to its fall) of dx / t and dy / t (m/s; x is the start
heading, y to its left, t the walked time: up to the fall, else the whole run), the
heading change (deg, counter-clockwise positive, unwrapped) and the turn rate (heading
change / t, deg/s). ``--gait NAME=SPEC`` (repeatable) adds a gait (a built-in name such
as ``fast``, or a gait file) beside the stock ones; ``--bar NAME=LOOP`` checks gait NAME
against the stock loop LOOP: its median must match or beat the stock one (forward:
dx / t >= the stock's; backward: dx / t <= the stock's; turn-left: turn rate >= the
stock's; turn-right: turn rate <= the stock's; side-left / side-right: at least 2 cm/s
of dy / t in that direction with a median |heading change| under 20 deg, since the
stock sidesteps mostly turn) and its survival must be at least 95 %.

Pure measurement: nothing is tuned. ``robust.robustness`` is not called as a whole: it
plays a whole number of cycles (30 s is 36.2 stock loops) and keeps no dy per trial, so
the rollouts here are its per-variant rollouts (sampler, ``score.simulate_and_score``,
one ``Simulator`` per rollout on a thread pool, results gathered in order so the worker
count never changes a number) on a ``Scenario`` with ``duration_s``.

Run: python benchmarks/steering.py [--trials 100] [--duration 30] [--mass 1.7]
         [--seed 0] [--ranges FILE|field] [--workers 2] [--moving-speed 0]
         [--mtn tests/data/stock_typea/typea_loops.mtn]
         [--gait NAME=SPEC ...] [--bar NAME=LOOP ...] [--json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

from evogait.cli.common import SEED, OneLineArgumentParser, argparse_number
from evogait.errors import EvogaitError, InputError
from evogait.evaluate.config import MAX_WORKERS
from evogait.gait import Gait, load_gait
from evogait.metrics import walked_time
from evogait.motionfile.read import read_motion
from evogait.motionfile.to_gait import motion_to_gait
from evogait.robot.params import RobotParams, check_mass_kg
from evogait.robust import RandomiseConfig, apply, draws, quantiles
from evogait.robust.config import resolve_ranges
from evogait.robust.robustness import MAX_TRIALS
from evogait.robust.stats import wilson_interval
from evogait.score import simulate_and_score
from evogait.sim.config import MAX_SIMULATED_S, MIN_DURATION_S
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import load_calibration

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MTN = ROOT / "tests/data/stock_typea/typea_loops.mtn"
"""The fixture cut from the stock BIO_PRM_HumanoidTypeA_en.mtn (its README says how)."""
STOCK_LOOPS: dict[str, tuple[int, int]] = {
    "forward": (36, 39),
    "backward": (48, 51),
    "turn-left": (60, 63),
    "turn-right": (72, 75),
    "side-left": (84, 87),
    "side-right": (96, 99),
}
"""Stock loop -> its page range (fact sheet section 11)."""
SURVIVAL_BAR = 0.95
"""Least survival rate (observed fraction of the variants) a gait must reach."""
SIDE_SPEED_BAR_M_S = 0.02
"""Least dy / t in the sidestep's direction, m/s."""
SIDE_HEADING_BAR_DEG = 20.0
"""Largest median |heading change| of a sidestep, deg."""
MEDIAN_KEYS = (
    "dx_speed_m_s",
    "dy_speed_m_s",
    "heading_change_deg",
    "abs_heading_change_deg",
    "turn_rate_deg_s",
)
"""Per-rollout values whose median over the variants is reported."""
# Which median each stock loop's bar compares, and which way is better (+1: larger).
BAR_RULES: dict[str, tuple[str, int]] = {
    "forward": ("dx_speed_m_s", +1),
    "backward": ("dx_speed_m_s", -1),
    "turn-left": ("turn_rate_deg_s", +1),
    "turn-right": ("turn_rate_deg_s", -1),
    "side-left": ("dy_speed_m_s", +1),
    "side-right": ("dy_speed_m_s", -1),
}


# ------------------------------------------------------------------ gaits
def stock_gaits(mtn_path: str | Path) -> dict[str, Gait]:
    """Every stock loop of a Type A motion file as a gait, as ``evogait import`` makes it."""
    motion = read_motion(mtn_path)
    calibration = load_calibration(None)
    return {
        name: motion_to_gait(motion, first, last, calibration)
        for name, (first, last) in STOCK_LOOPS.items()
    }


def parse_pairs(values: list[str], flag: str) -> list[tuple[str, str]]:
    """NAME=VALUE arguments as pairs; one line for a malformed one."""
    pairs = []
    for value in values:
        name, sep, rest = value.partition("=")
        if not sep or not name or not rest:
            raise InputError(f"{flag}: expected NAME=VALUE, got {value[:80]!r}")
        pairs.append((name, rest))
    return pairs


# ----------------------------------------------------------- measurement
def outcome(metrics: dict[str, Any]) -> dict[str, Any]:
    """One rollout's survival, speeds along and across the start heading, and turn."""
    t = walked_time(metrics)
    dx, dy, heading = metrics["dx_m"], metrics["dy_m"], metrics["heading_change_deg"]

    def per_s(value: float | None) -> float | None:
        return value / t if value is not None and t else None

    return {
        "survived": not (metrics["fell"] or metrics["unstable"]),
        "time_s": t,
        "dx_m": dx,
        "dy_m": dy,
        "dx_speed_m_s": per_s(dx),
        "dy_speed_m_s": per_s(dy),
        "heading_change_deg": heading,
        "abs_heading_change_deg": None if heading is None else abs(heading),
        "turn_rate_deg_s": per_s(heading),
    }


def rollout(gait: Gait, robot: RobotParams, duration_s: float) -> dict[str, Any]:
    """``outcome`` of ``gait`` played ``duration_s`` simulated seconds on ``robot``."""
    with Simulator(1) as sim:
        (scored,) = simulate_and_score(sim, [gait], Scenario(robot=robot, duration_s=duration_s))
    return outcome(scored.metrics)


def summary(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """Survival with its Wilson 95 % interval and the medians over the variants."""
    n = len(trials)
    k = sum(o["survived"] for o in trials)
    lo, hi = wilson_interval(k, n)
    return {
        "trials": n,
        "survived": k,
        "survival": k / n,
        "survival_wilson_lo": lo,
        "survival_ci95": [lo, hi],
        "median": {key: quantiles([o[key] for o in trials])["median"] for key in MEDIAN_KEYS},
    }


def measure(
    gaits: dict[str, Gait],
    trials: int,
    mass_kg: float,
    duration_s: float,
    ranges: RandomiseConfig,
    seed: int,
    *,
    moving_speed: int = 0,
    num_workers: int = 2,
    progress_fn: Callable[[int, int], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Each gait on its nominal robot and on ``trials`` variants of it.

    Args:
      gaits: name -> gait, in table order.
      trials: random variants, 1..MAX_TRIALS (trial t of key (seed, 0, 0)).
      mass_kg: total robot mass in kg.
      duration_s: simulated seconds per rollout.
      ranges: the ``[randomise]`` ranges.
      seed: root seed of the variants.
      moving_speed: AX-12 moving-speed register of every servo (0 = no limit).
      num_workers: threads; never changes a number.
      progress_fn: progress_fn(done, total) after each rollout.

    Returns:
      name -> {'robot', 'period_s', 'nominal' (outcome), 'variants' (summary),
      'per_trial' (outcomes in trial order)}.
    """
    values = draws((seed, 0, 0), trials, ranges)
    jobs: list[tuple[str, RobotParams]] = []
    for name, gait in gaits.items():
        base = RobotParams(mass_kg=mass_kg, name=gait.robot)
        base = replace(base, servo=replace(base.servo, moving_speed=moving_speed))
        jobs += [(name, base)] + [(name, apply(base, v)) for v in values]
    results = []
    with ThreadPoolExecutor(max_workers=num_workers) as pool:
        for result in pool.map(lambda job: rollout(gaits[job[0]], job[1], duration_s), jobs):
            results.append(result)
            if progress_fn is not None:
                progress_fn(len(results), len(jobs))
    out = {}
    for i, (name, gait) in enumerate(gaits.items()):
        nominal, *per_trial = results[i * (trials + 1) : (i + 1) * (trials + 1)]
        out[name] = {
            "robot": gait.robot,
            "period_s": float(gait.period_s),
            "nominal": nominal,
            "variants": summary(per_trial),
            "per_trial": per_trial,
        }
    return out


def bar_check(name: str, loop: str, rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Does gait ``name`` match or beat stock loop ``loop`` (module docstring)?

    Args:
      name: the gait's row in ``rows``.
      loop: the stock loop it is held against (a key of BAR_RULES).
      rows: ``measure``'s rows by gait name.

    Returns:
      The check: 'criterion' (text), the median 'value' of 'key' against 'target' and
      'speed_ok' (the speed or turn rate alone); for a sidestep the median |heading
      change| 'heading' and 'heading_ok'; 'median_ok' (both), 'survival_ok', 'passed',
      and 'failed': the names of the criteria missed ('speed' or 'turn rate',
      'heading', 'survival'; empty when passed).
    """
    key, sign = BAR_RULES[loop]
    ours = rows[name]["variants"]
    value = ours["median"][key]
    heading = None
    if loop.startswith("side-"):
        target = sign * SIDE_SPEED_BAR_M_S
        heading = ours["median"]["abs_heading_change_deg"]
        heading_ok = heading is not None and heading < SIDE_HEADING_BAR_DEG
        what = f"{key} {'>=' if sign > 0 else '<='} {target:+g}, median |heading| < 20 deg"
    else:
        target = rows[loop]["variants"]["median"][key]
        heading_ok = True
        what = f"{key} {'>=' if sign > 0 else '<='} stock {loop}'s median"
    speed_ok = value is not None and target is not None and sign * (value - target) >= 0
    survival_ok = ours["survival"] >= SURVIVAL_BAR
    failed = [
        criterion
        for criterion, ok in (
            ("turn rate" if key == "turn_rate_deg_s" else "speed", speed_ok),
            ("heading", heading_ok),
            ("survival", survival_ok),
        )
        if not ok
    ]
    return {
        "gait": name,
        "loop": loop,
        "criterion": what,
        "key": key,
        "value": value,
        "target": target,
        "speed_ok": bool(speed_ok),
        "heading": heading,
        "heading_ok": bool(heading_ok),
        "median_ok": bool(speed_ok and heading_ok),
        "survival": ours["survival"],
        "survival_ok": survival_ok,
        "failed": failed,
        "passed": not failed,
    }


# ------------------------------------------------------------------ output
def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def table(rows: dict[str, dict[str, Any]]) -> str:
    """The nominal and the variant results as fixed-width text (at most 100 columns)."""
    width = max(len("gait"), *(len(n) for n in rows))
    trials = next(iter(rows.values()))["variants"]["trials"]
    cols = f"{'dx/t':>7} {'dy/t':>7} {'heading':>7} {'rate':>6}"
    units = f"{'m/s':>7} {'m/s':>7} {'deg':>7} {'deg/s':>6}"
    lines = [
        f"{'':<{width}} {'nominal robot':<35}| {trials} variants: survival, medians",
        f"{'gait':<{width}} {'':>5} {cols} | {'stood':>7} {'W. lo':>5} {cols}",
        f"{'':<{width}} {'':>5} {units} | {'':>7} {'95 %':>5} {units}",
    ]

    def numbers(o: dict[str, Any]) -> str:
        return (
            f"{_num(o['dx_speed_m_s'], '+.4f'):>7} {_num(o['dy_speed_m_s'], '+.4f'):>7} "
            f"{_num(o['heading_change_deg'], '+.1f'):>7} {_num(o['turn_rate_deg_s'], '+.2f'):>6}"
        )

    for name, r in rows.items():
        n, v = r["nominal"], r["variants"]
        stood = f"{v['survived']}/{v['trials']}"
        lines.append(
            f"{name:<{width}} {'stood' if n['survived'] else 'fell':>5} {numbers(n)} | "
            f"{stood:>7} {v['survival_wilson_lo']:>5.3f} {numbers(v['median'])}"
        )
    return "\n".join(lines)


def bar_lines(bars: list[dict[str, Any]]) -> str:
    """One line per bar check: verdict (a FAIL names the criteria it failed on), the
    median against its target, a sidestep's median |heading change|, the survival."""
    lines = []
    for b in bars:
        verdict = "PASS" if b["passed"] else f"FAIL on {', '.join(b['failed'])}"
        heading = ""
        if b["loop"].startswith("side-"):
            heading = (
                f"; median |heading| {_num(b['heading'], '.1f')} deg vs < "
                f"{SIDE_HEADING_BAR_DEG:g}: {'ok' if b['heading_ok'] else 'too large'}"
            )
        lines.append(
            f"bar {b['gait']} vs stock {b['loop']}: {verdict} "
            f"(median {b['key']} {_num(b['value'], '+.4g')} vs {_num(b['target'], '+.4g')}: "
            f"{'ok' if b['speed_ok'] else 'short'}{heading}; survival {b['survival']:.0%} "
            f"{'>=' if b['survival_ok'] else '<'} {SURVIVAL_BAR:.0%})"
        )
    return "\n".join(lines)


# -------------------------------------------------------------------- CLI
def build_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = OneLineArgumentParser(prog="steering.py", description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=argparse_number(int, 1, MAX_TRIALS), default=100)
    ap.add_argument(
        "--duration", type=argparse_number(float, MIN_DURATION_S, MAX_SIMULATED_S), default=30.0,
        help="simulated s per rollout",
    )  # fmt: skip
    ap.add_argument("--mass", type=argparse_number(float), default=1.7, help="robot mass in kg")
    ap.add_argument("--seed", type=argparse_number(int, SEED.lo, SEED.hi), default=0)
    ap.add_argument(
        "--ranges", default=None, help="TOML/JSON [randomise] table, or default or field"
    )
    ap.add_argument(
        "--workers", type=argparse_number(int, 1, MAX_WORKERS), default=2, help="threads"
    )
    ap.add_argument(
        "--moving-speed", type=argparse_number(int, 0, 1023), default=0,
        help="AX-12 moving-speed register of every servo (0 = no limit)",
    )  # fmt: skip
    ap.add_argument("--mtn", default=str(DEFAULT_MTN), help="Type A motion file")
    ap.add_argument(
        "--gait", action="append", default=[], metavar="NAME=SPEC",
        help="another gait to measure (built-in name or gait file); repeatable",
    )  # fmt: skip
    ap.add_argument(
        "--bar", action="append", default=[], metavar="NAME=LOOP",
        help=f"check gait NAME against stock LOOP ({', '.join(STOCK_LOOPS)}); repeatable",
    )  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = build_args(argv)
    try:
        try:
            mass = check_mass_kg(args.mass)
        except ValueError as exc:
            raise InputError(f"--mass: {exc}, got {args.mass:g}") from None
        ranges = resolve_ranges(args.ranges)
        gaits = stock_gaits(args.mtn)
        for name, spec in parse_pairs(args.gait, "--gait"):
            if name in gaits:
                raise InputError(f"--gait: name {name!r} is taken (stock: {', '.join(gaits)})")
            gaits[name] = load_gait(spec)
        pairs = parse_pairs(args.bar, "--bar")
        for name, loop in pairs:
            if name not in gaits:
                raise InputError(f"--bar: no gait {name!r}; gaits: {', '.join(gaits)}")
            if loop not in STOCK_LOOPS:
                raise InputError(f"--bar: no stock loop {loop!r}; loops: {', '.join(STOCK_LOOPS)}")
    except EvogaitError as exc:
        print(f"steering.py: error: {exc}", file=sys.stderr)
        return exc.exit_code
    last = {"t": 0.0}

    def progress(done: int, total: int) -> None:
        now = time.monotonic()
        if done == total or now - last["t"] > 10.0:
            last["t"] = now
            print(f"steering: {done}/{total} rollouts", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    rows = measure(
        gaits, args.trials, mass, args.duration, ranges, args.seed,
        moving_speed=args.moving_speed, num_workers=args.workers, progress_fn=progress,
    )  # fmt: skip
    bars = [bar_check(name, loop, rows) for name, loop in pairs]
    wall_s = time.perf_counter() - t0
    settings = {
        "mtn": args.mtn,
        "mtn_sha256": hashlib.sha256(Path(args.mtn).read_bytes()).hexdigest(),
        "pages": {name: f"{a}-{b}" for name, (a, b) in STOCK_LOOPS.items()},
        "gaits": dict(parse_pairs(args.gait, "--gait")),
        "mass_kg": mass,
        "duration_s": args.duration,
        "trials": args.trials,
        "seed": args.seed,
        "moving_speed": args.moving_speed,
        "workers": args.workers,
        "ranges": ranges.model_dump(mode="json"),
    }
    if args.json:
        doc = {"settings": settings, "gaits": rows, "bars": bars, "wall_s": wall_s}
        print(json.dumps(doc, allow_nan=False))
        return 0
    print(
        f"{args.mass:g} kg, {args.duration:g} s a rollout, moving speed {args.moving_speed}; "
        f"nominal robot, then {args.trials} random variants (seed {args.seed}, "
        f"{'ranges ' + args.ranges if args.ranges else 'default ranges'}); "
        f"t = walked time; {wall_s:.0f} s on {args.workers} workers"
    )
    print(table(rows))
    if bars:
        print(bar_lines(bars))
    return 0


if __name__ == "__main__":
    sys.exit(main())
