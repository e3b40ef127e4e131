"""How robust are gaits on randomised physics? One table over N random variants.

For each gait (a built-in name such as ``original``, a gait file, a run directory,
meaning its ``best.json``, or pages of a RoboPlus motion file, ``FILE.mtn:A-B``,
imported as ``evogait import FILE --pages A-B`` does; ``--gait NAME=SPEC`` names a row)
on its robot at one mass (default 1.7 kg, the physical robot), over N random variants of
each range set of ``--ranges`` (comma-separated: ``default``, ``field`` (what a real
Type A may be, experiments/ranges/field.toml) or FILE) drawn from one seed, open loop
and/or with the gyro balance law (``--balance``: on with the gains the gait file carries
in ``meta.balance``, else the defaults, or both):
survival with its Wilson 95 % interval, the median and p10 speed, the median and p10 of
dx, the fraction of trials that end within 15 degrees of their heading, and the gait's
distance (eq. 2.4) and dx on the nominal model (one simulation, with the row's balance).
Every number comes from ``evogait.robust.robustness`` (the test of ``evogait
robustness``) and ``evogait.score``; within a range set every gait and balance mode
meets the same variants (common random numbers), so rows compare fairly. ``--duration
S`` plays each gait for round(S / period) cycles instead of ``--cycles``.

Measured 2026-12-24 at e41e3f5 on a shared 2-core AMD EPYC (other jobs running), issue
23's table in one run: ``nice -n 19 python benchmarks/robustness.py --trials 30 --duration
20 --mass 1.7 --workers 2 --balance --ranges default,field --gait fast=fast --gait
stock=tests/data/stock_typea/typea_loops.mtn:36-39`` (30 variants per range set, seed 0,
20 s at 1.7 kg; balance at the default gains; <15 deg: trials ending within 15 degrees of
their heading; columns of dx left out here):

    gait   ranges   bal   survived  (95 % CI)   speed med  speed p10  <15 deg  nominal dx
                                                    m/s        m/s                     m
    fast   default  off    30/30   (89%-100%)    +0.1131    +0.1031      77%      +2.270
    stock  default  off    30/30   (89%-100%)    +0.0874    +0.0766      40%      +1.754
    fast   default  on     30/30   (89%-100%)    +0.0967    +0.0423      40%      +1.317
    stock  default  on     30/30   (89%-100%)    +0.0900    +0.0811      63%      +1.750
    fast   field    off    30/30   (89%-100%)    +0.0680    -0.0102      23%      +2.270
    stock  field    off    27/30   (74%-97%)     +0.0842    +0.0339      23%      +1.754
    fast   field    on     30/30   (89%-100%)    +0.0703    -0.0189      20%      +1.317
    stock  field    on     30/30   (89%-100%)    +0.0798    -0.0094      23%      +1.750

On the default ranges `fast` leads (11.3 vs 8.7 cm/s, p10 10.3 vs 7.7); on `field` it
loses the lead (6.8 vs 8.4 cm/s, p10 -1.0 vs 3.4) though it stands 30/30 to the stock
walk's 27/30; balance at the default gains makes the stock walk stand 30/30 on `field`
and helps neither `fast` nor the speeds.

Run: python benchmarks/robustness.py [--trials 100] [--mass 1.7] [--seed 0]
         [--ranges default,field] [--cycles 5 | --duration 20] [--balance [on|both]]
         [--json] [--plot DIR [--reference NAME] [--force]] [GAIT ...] [--gait NAME=SPEC ...]

``--plot DIR`` also draws each row's median against its p10 speed, a panel per range set
(``DIR/robustness_speeds.png`` and ``.svg``; existing figures are replaced only with
``--force``, and never in a run directory's tree); ``--reference NAME`` draws the fast walk's
bars against that row (1.5x its median, its p10) and shades where a walk meets both.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

from evogait.balance import BalanceConfig
from evogait.balance.config import balance_for
from evogait.balance.law import GAIN_NAMES
from evogait.errors import EvogaitError, InputError
from evogait.gait import load_gait
from evogait.outputs import check_output
from evogait.robot.params import RobotParams, check_mass_kg
from evogait.robust import RandomiseConfig, robustness
from evogait.robust.config import resolve_ranges
from evogait.score import score_batch
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario

FLAGS = {"num_cycles": "--cycles", "num_workers": "--workers"}
"""Library parameter -> this script's flag, where the names differ."""
HEADING_DEG = 15.0
"""A trial keeps its heading when it ends within this many degrees of it."""
BALANCE_MODES = {"off": (False,), "on": (True,), "both": (False, True)}
"""``--balance`` -> the balance settings each gait is played with (True: ``balance_law``)."""
_MTN_PAGES = re.compile(r"^(?P<path>.+\.mtn):(?P<pages>\d+-\d+)$", re.I)


def gait_spec(spec: str) -> str:
    """A run directory stands for its best.json; anything else is given to load_gait."""
    path = Path(spec)
    return str(path / "best.json") if path.is_dir() else spec


def load_any(spec: str):  # noqa: ANN201 - a Gait
    """A gait from ``spec``: ``FILE.mtn:A-B`` (pages imported with the default
    calibration, as ``evogait import`` does), else ``load_gait(gait_spec(spec))``."""
    m = _MTN_PAGES.match(spec)
    if m is None:
        return load_gait(gait_spec(spec))
    from evogait.motionfile.read import read_motion
    from evogait.motionfile.to_gait import motion_to_gait, parse_page_range
    from evogait.transfer.calibration import load_calibration

    motion = read_motion(m["path"])
    first, last = parse_page_range(m["pages"], len(motion.pages))
    return motion_to_gait(motion, first, last, load_calibration(None))


def named_gaits(positional: list[str], named: list[str]) -> list[tuple[str, str]]:
    """(row name, spec) of every gait: positional specs name themselves, ``NAME=SPEC``."""
    out = [(spec, spec) for spec in positional]
    for item in named:
        name, sep, spec = item.partition("=")
        if not sep or not name or not spec:
            raise InputError(f"--gait: expected NAME=SPEC, got {item!r}")
        out.append((name, spec))
    if not out:
        raise InputError("no gait: give GAIT or --gait NAME=SPEC")
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise InputError(f"--gait: a row name twice in {', '.join(names)}")
    return out


def range_sets(text: str | None) -> list[tuple[str, RandomiseConfig]]:
    """``--ranges``: comma-separated sets (default, field or a file), each resolved."""
    if text is None:
        return [("default", resolve_ranges(None))]
    names = [t.strip() for t in text.split(",")]
    if any(not n for n in names):
        raise InputError(f"--ranges: an empty name in {text!r}")
    return [(n, resolve_ranges(None if n == "default" else n)) for n in names]


def cycles_for(gait, args) -> int:  # noqa: ANN001
    """Cycles per rollout: --cycles, or round(--duration / period) (at least 1)."""
    if args.duration is None:
        return args.cycles
    return max(1, round(args.duration / float(gait.period_s)))


def nominal_distance(gait, base: RobotParams, num_cycles: int, balance=None) -> dict:  # noqa: ANN001
    """Distance (eq. 2.4), dx and fall of ``gait`` on the nominal robot: one simulation
    (with ``balance``'s gyro law when it is enabled)."""
    from evogait.balance.loop import run_balanced

    sc = Scenario(robot=base, num_cycles=num_cycles)
    with Simulator(1) as sim:
        (scored,) = score_batch(
            run_balanced(sim, [gait], sc, balance or BalanceConfig()), [gait], sc
        )
    m = scored.metrics
    return {"distance_m": m["distance_m"], "dx_m": m["dx_m"], "fell": bool(m["fell"])}


def balance_law(spec: str) -> BalanceConfig:
    """The balance a row with balance on plays ``spec`` with: the gains its gait file
    carries (``meta.balance``, as ``evogait simulate --balance`` takes them), else the
    defaults (built-in gaits and motion-file pages carry none)."""
    if _MTN_PAGES.match(spec):
        return BalanceConfig(enabled=True)
    return balance_for("on", gait_spec(spec))


def row(
    spec: str,
    args,  # noqa: ANN001
    ranges: RandomiseConfig,
    *,
    name: str | None = None,
    ranges_name: str | None = None,
    balance: bool = False,
) -> dict:
    """robustness() of one gait, reduced to the table's columns."""
    name = name or spec
    gait = load_any(spec)
    base = RobotParams(mass_kg=args.mass, name=gait.robot)
    cycles = cycles_for(gait, args)
    law = balance_law(spec) if balance else None
    last = {"t": 0.0}
    label = f"{name} [{ranges_name or 'ranges'}, balance {'on' if balance else 'off'}]"

    def progress(done: int, total: int, what: str) -> None:
        now = time.monotonic()
        if done == total or now - last["t"] > 2.0:
            last["t"] = now
            print(f"{label}: {done}/{total} rollouts ({what})", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    r = robustness(
        gait,
        args.trials,
        base,
        ranges,
        args.seed,
        num_cycles=cycles,
        sensitivity_steps=0,
        num_workers=args.workers,
        progress_fn=progress,
        balance=law,
    )
    headings = [t["heading_change_deg"] for t in r["per_trial"]]
    kept = sum(abs(h) < HEADING_DEG for h in headings)
    return {
        "gait": name,
        "spec": spec,
        "ranges": ranges_name or (args.ranges or "default"),
        "balance": bool(balance),
        "gains": [getattr(law, g) for g in GAIN_NAMES] if law is not None else None,
        "robot": gait.robot,
        "mass_kg": r["mass_kg"],
        "trials": r["trials"],
        "seed": r["seed"],
        "num_cycles": r["num_cycles"],
        "period_s": float(gait.period_s),
        "survived": r["survived"],
        "success_rate": r["success_rate"],
        "success_ci95": r["success_ci95"],
        "speed_median_m_s": r["speed_m_s"]["median"],
        "speed_p10_m_s": r["speed_m_s"]["p10"],
        "dx_median_m": r["dx_m"]["median"],
        "dx_p10_m": r["dx_m"]["p10"],
        "heading_kept": kept,
        "heading_kept_frac": kept / r["trials"],
        "walk_pass_frac": r["walk"]["pass_rate"],
        "airborne_median": (r["walk"]["airborne_share"] or {}).get("median"),
        "nominal": nominal_distance(gait, base, cycles, law),
        "wall_s": time.perf_counter() - t0,
    }


def _num(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _pct(value: float | None, fmt: str) -> str:
    """A share as a percentage (the walk check's columns), n/a where not measured."""
    return "n/a" if value is None else format(value, fmt).rstrip("%")


def table(rows: list[dict]) -> str:
    """The rows as a fixed-width text table."""
    width = max(len("gait"), *(len(r["gait"]) for r in rows))
    bw = max(3, *(len("/".join(f"{g:g}" for g in r["gains"])) for r in rows if r.get("gains")), 3)
    rw = max(len("ranges"), *(len(r.get("ranges", "")) for r in rows))
    head = (
        f"{'gait':<{width}}  {'ranges':<{rw}}  {'bal':>{bw}}  {'mass':>5}  {'survived':>9}  "
        f"{'survival (95 % CI)':>18}  {'speed med':>9}  {'speed p10':>9}  {'<15 deg':>7}  "
        f"{'dx med':>7}  {'dx p10':>7}  {'walk ok':>7}  {'feet off':>8}  "
        f"{'nominal dist':>12}  {'nominal dx':>10}"
    )
    units = (
        f"{'':<{width}}  {'':<{rw}}  {'':>{bw}}  {'kg':>5}  {'':>9}  {'':>18}  {'m/s':>9}  "
        f"{'m/s':>9}  {'':>7}  {'m':>7}  {'m':>7}  {'%':>7}  {'med %':>8}  {'m':>12}  {'m':>10}"
    )
    lines = [head, units]
    for r in rows:
        lo, hi = r["success_ci95"]
        n = r["nominal"]
        fell = " (fell)" if n["fell"] else ""
        survived = f"{r['survived']}/{r['trials']}"
        rate = f"{r['success_rate']:.0%} ({lo:.0%}-{hi:.0%})"
        bal = "/".join(f"{g:g}" for g in r["gains"]) if r.get("gains") else "off"
        lines.append(
            f"{r['gait']:<{width}}  {r.get('ranges', ''):<{rw}}  {bal:>{bw}}  "
            f"{r['mass_kg']:>5.2f}  {survived:>9}  {rate:>18}  "
            f"{_num(r['speed_median_m_s'], '+.4f'):>9}  {_num(r['speed_p10_m_s'], '+.4f'):>9}  "
            f"{r['heading_kept_frac']:>7.0%}  {_num(r['dx_median_m'], '+.3f'):>7}  "
            f"{_num(r['dx_p10_m'], '+.3f'):>7}  {_pct(r.get('walk_pass_frac'), '.0%'):>7}  "
            f"{_pct(r.get('airborne_median'), '.2%'):>8}  {_num(n['distance_m'], '.3f'):>12}  "
            f"{_num(n['dx_m'], '+.3f'):>10}{fell}"
        )
    return "\n".join(lines)


BAR_MEDIAN_FACTOR = 1.5
"""The fast walk's median bar: at least this times the reference walk's median speed."""


FIGURE_STEM = "robustness_speeds"
FIGURE_SUFFIXES = (".png", ".svg")
"""``--plot DIR`` writes ``DIR/robustness_speeds.png`` and ``.svg``."""


def plot(rows: list[dict], out_dir: str | Path, reference: str | None = None) -> list[Path]:
    """``speeds_figure`` written as ``robustness_speeds.png`` and ``.svg`` in ``out_dir``.

    Returns:
      The two paths (PNG first).
    """
    import matplotlib.pyplot as plt

    from evogait.viz.plots import save_figure

    fig = speeds_figure(rows, reference)
    paths = save_figure(fig, out_dir, FIGURE_STEM)
    plt.close(fig)
    return paths


def speeds_figure(rows: list[dict], reference: str | None = None):  # noqa: ANN201 - a Figure
    """Each row's median against its p10 speed (cm/s), one panel per range set. With
    ``reference`` (a row name), each panel also draws the fast walk's bars against that gait's
    open-loop row: 1.5x its median speed (a dashed vertical line) and its p10 (a dotted
    horizontal one), and shades where a walk meets both."""
    import matplotlib.pyplot as plt

    sets = list(dict.fromkeys(r["ranges"] for r in rows))
    names = list(dict.fromkeys(r["gait"] for r in rows))
    colour = {n: f"C{i % 10}" for i, n in enumerate(names)}
    shown = [
        r for r in rows if r["speed_median_m_s"] is not None and r["speed_p10_m_s"] is not None
    ]
    xs = [r["speed_median_m_s"] * 100 for r in shown] or [0.0]
    ys = [r["speed_p10_m_s"] * 100 for r in shown] or [0.0]
    fig, axes = plt.subplots(
        1, len(sets), figsize=(5.2 * len(sets), 4.4), sharex=True, sharey=True,
        layout="constrained", squeeze=False,
    )  # fmt: skip
    for ax, set_name in zip(axes[0], sets, strict=True):
        here = [r for r in shown if r["ranges"] == set_name]
        ref = next((r for r in here if r["gait"] == reference and not r["balance"]), None)
        x_hi, y_hi = max(xs) * 1.15 + 0.5, max(ys) * 1.15 + 0.5
        if ref is not None:
            x_bar = BAR_MEDIAN_FACTOR * ref["speed_median_m_s"] * 100
            y_bar = ref["speed_p10_m_s"] * 100
            x_hi, y_hi = max(x_hi, x_bar * 1.15), max(y_hi, y_bar + 2.0)
            ax.axvline(x_bar, color="0.35", ls="--", lw=1,
                       label=f"{BAR_MEDIAN_FACTOR:g}x {reference}'s median")  # fmt: skip
            ax.axhline(y_bar, color="0.35", ls=":", lw=1, label=f"{reference}'s p10")
            ax.fill_between([x_bar, x_hi], y_bar, y_hi, color="tab:green", alpha=0.1, lw=0,
                            label="meets both")  # fmt: skip
        for r in here:
            x, y = r["speed_median_m_s"] * 100, r["speed_p10_m_s"] * 100
            c = colour[r["gait"]]
            bal = r.get("gains") is not None
            label = f"{r['gait']}{' + balance' if bal else ''}"
            ax.scatter([x], [y], s=46, zorder=3, marker="^" if bal else "o", label=label,
                       edgecolors=c, facecolors="none" if bal else c)  # fmt: skip
            ax.annotate(f"{r['survived']}/{r['trials']}", (x, y), xytext=(5, 4), fontsize=7,
                        textcoords="offset points", color="0.3")  # fmt: skip
        ax.set_xlim(min(0.0, min(xs) * 1.15), x_hi)
        ax.set_ylim(min(0.0, min(ys) * 1.15 - 0.5), y_hi)
        trials = here[0]["trials"] if here else "no"
        ax.set_title(f"{set_name} ranges, {trials} trials")
        ax.set_xlabel("median speed (cm/s)")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("10th-percentile speed (cm/s)")
    handles: dict[str, object] = {}
    for ax in axes[0]:  # one legend for the figure: every gait once, then the bars
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside right center", fontsize=8)
    mass = rows[0]["mass_kg"] if rows else 0.0
    fig.suptitle(f"Speeds over random variants at {mass:g} kg; by each point, the trials "
                 "survived", fontsize=9, color="0.3")  # fmt: skip
    return fig


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "gaits", nargs="*", metavar="GAIT", help="original, a gait file, RUN_DIR or FILE.mtn:A-B"
    )
    ap.add_argument(
        "--gait", action="append", default=[], metavar="NAME=SPEC", help="a named gait row"
    )
    ap.add_argument("--trials", type=int, default=100, help="random variants per gait")
    ap.add_argument("--mass", type=float, default=1.7, help="robot mass in kg")
    ap.add_argument("--seed", type=int, default=0, help="seed of the variants")
    ap.add_argument(
        "--ranges",
        default=None,
        help="comma-separated range sets: default, field or a TOML/JSON [randomise] file",
    )
    ap.add_argument("--cycles", type=int, default=5, help="gait cycles per rollout")
    ap.add_argument(
        "--duration", type=float, default=None, help="seconds per rollout (instead of --cycles)"
    )
    ap.add_argument(
        "--balance",
        nargs="?",
        const="both",
        default="off",
        choices=tuple(BALANCE_MODES),
        help="gyro balance (the gait file's gains, else the defaults): off, on, or both",
    )
    ap.add_argument("--workers", type=int, default=None, help="threads (default: per core)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    ap.add_argument("--plot", metavar="DIR", help="also draw median against p10 speed in DIR")
    ap.add_argument("--force", action="store_true", help="with --plot: replace its figures")
    ap.add_argument(
        "--reference",
        metavar="NAME",
        help="with --plot: draw the fast walk's bars against this row",
    )
    args = ap.parse_args()
    try:
        try:
            args.mass = check_mass_kg(args.mass)
        except ValueError as exc:
            raise InputError(f"--mass: {exc}, got {args.mass}") from None
        if args.duration is not None and not 0 < args.duration <= 600:
            raise InputError(f"--duration: must be in (0, 600] s, got {args.duration:g}")
        gaits = named_gaits(args.gaits, args.gait)
        if args.reference is not None and args.reference not in [n for n, _ in gaits]:
            raise InputError(f"--reference: no row named {args.reference!r}")
        if args.reference is not None and args.plot is None:
            raise InputError("--reference: draws on the plot; give --plot DIR too")
        if args.plot is not None:  # the one output rule, for both figures, before any work
            check_output(args.plot, folder=True)
            for suffix in FIGURE_SUFFIXES:
                check_output(Path(args.plot) / f"{FIGURE_STEM}{suffix}", force=args.force)
        sets = range_sets(args.ranges)
        rows = [
            row(spec, args, ranges, name=name, ranges_name=set_name, balance=bal)
            for set_name, ranges in sets
            for bal in BALANCE_MODES[args.balance]
            for name, spec in gaits
        ]
    except EvogaitError as exc:
        # Library messages name parameters as `name`; here they are --flags.
        message = re.sub(r"`(\w+)`", lambda m: FLAGS.get(m[1], "--" + m[1]), str(exc))
        print(f"robustness.py: error: {message}", file=sys.stderr)
        return exc.exit_code
    if args.plot is not None:
        for path in plot(rows, args.plot, args.reference):
            print(f"robustness.py: wrote {path}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, allow_nan=False))
    else:
        length = f"{args.duration:g} s" if args.duration is not None else f"{args.cycles} cycles"
        print(
            f"{args.trials} random variants per gait and range set (seed {args.seed}, {length}, "
            f"{args.mass:g} kg); bal: gyro balance off, or its gains (knee/ankle pitch/hip roll/"
            "ankle roll: the gait file's own, else the defaults); <15 deg: trials that end "
            "within 15 degrees of their heading; nominal: the unvaried robot"
        )
        print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
