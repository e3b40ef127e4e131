"""The CEABOT 2017 fast walk in the simulator: open loop, then with gyro balance.

The gait is pages 5-6 (``fst_F_R_L_M``, ``fst_F_L_R_M``) of the team's motion file
(aniolgarcia/Bioloid_CEABOT17, ``useful/mtn pages/ceabot_motions_real.mtn``; the
fixture tests/data/ceabot/ceabot_fast.mtn keeps those pages byte for byte), imported as
``evogait import FILE --pages 5-6`` does: 6 keyframes of 0.072 s at speed rate 2.0, a
0.216 s cycle (one stride of each foot). Both pages link nowhere (next and exit 0,
repeat 1): the team's C program chains them (start page 3 or 4, end page 7 or 8), and
page 6's last pose leads into page 5's first (the arm swing 135-235-285-335-235-185
ticks on ID 1 closes), so 5-6 alone is the loop. The pages' inertial-force field is 32,
not the walk pages' usual 5; the importer does not use it.

For each gain set (ticks per ADC count on knee, ankle pitch, hip roll, ankle roll;
``evogait.balance``, filter 0.5, limit 40 ticks) on the nominal robot at 1.7 kg: one
rollout of 10 cycles (2.16 s; "10 strides": it is up at the end) and one of 20 s, each
as ``evogait simulate --balance K,A,H,R`` plays it. Columns: whether 10 cycles stood,
the cycles it stood of 20 s (time to fall / period), dx and speed over the 10 cycles
(dx over the time walked), dx, dy and heading change at the end of the 20 s rollout.

Measured (python benchmarks/ceabot.py: 1.7 kg, nominal robot; 6 s on a shared 2-core CPU):

    gains (K,A,H,R)     10 cyc  stood/20 s  dx10 m  v10 m/s  dx20 m   dy20 m  head deg
    open loop               no      4.4/93  +0.369   +0.393  +0.369   +0.066     -40.0
    all 0.05                no      4.6/93  +0.351   +0.351  +0.351   +0.033     -24.8
    all 0.1 (defaults)      no      5.1/93  +0.356   +0.324  +0.356   +0.027     +15.7
    all 0.2                 no      7.2/93  +0.387   +0.248  +0.387   -0.043     +17.2
    pitch 0.05              no      4.2/93  +0.329   +0.366  +0.329   +0.070     -15.0
    pitch 0.1               no      4.9/93  +0.350   +0.330  +0.350   +0.012      -1.0
    pitch 0.2               no      5.9/93  +0.399   +0.312  +0.399   -0.013     +12.0
    roll 0.05               no      4.5/93  +0.371   +0.379  +0.371   +0.045     -47.1
    roll 0.1                no      4.2/93  +0.350   +0.389  +0.350   +0.052     -26.8
    roll 0.2                no      4.2/93  +0.355   +0.395  +0.355   +0.031     -20.9
    pitch 0.5              yes     12.5/93  +0.517   +0.239  +0.522   +0.062     -48.5
    knee 0.5               yes     14.8/93  +0.564   +0.261  +0.804   +0.354     +11.3
    ankle pitch 0.5        yes       93/93  +0.597   +0.276  +5.272   -1.727     -16.7

So no set of the small sweep (0.05-0.2 on every group, on pitch only or roll only)
keeps it up for 10 strides: open loop it falls at 0.94 s (4.4 cycles), the default
gains add 0.16 s. Stronger pitch feedback does: 0.5 ticks per count on the knees and
ankles, or on either alone, walks the 10 strides at 24-28 cm/s, and ankle pitch alone
(0, 0.5, 0, 0) walks the whole 20 s (5.3 m forward, 26 cm/s, but it drifts 1.7 m to the
right). Which sets stand is sensitive to the gains (pitch 0.4 falls at 2.1 s, 0.6
stands 10 cycles but turns round, 0.7 falls), so these are single rollouts of a chaotic
system, not a margin.

Run: python benchmarks/ceabot.py [--mtn FILE] [--mass 1.7] [--tiny] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from evogait.balance import BalanceConfig
from evogait.balance.loop import run_balanced
from evogait.errors import EvogaitError, InputError
from evogait.metrics import speed_m_s
from evogait.motionfile.read import read_motion
from evogait.motionfile.to_gait import motion_to_gait
from evogait.robot.params import RobotParams, check_mass_kg
from evogait.score import score_batch
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import load_calibration

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests/data/ceabot/ceabot_fast.mtn"
PAGES = (5, 6)
"""The fast walk's loop pages (fst_F_R_L_M, fst_F_L_R_M)."""
STRIDES = 10
"""Cycles the walk must stand ("10 strides")."""
LONG_S = 20.0
"""The long rollout, seconds."""
GAIN_SETS: dict[str, tuple[float, float, float, float] | None] = {
    "open loop": None,
    "all 0.05": (0.05,) * 4,
    "all 0.1 (defaults)": (0.1,) * 4,
    "all 0.2": (0.2,) * 4,
    "pitch 0.05": (0.05, 0.05, 0.0, 0.0),
    "pitch 0.1": (0.1, 0.1, 0.0, 0.0),
    "pitch 0.2": (0.2, 0.2, 0.0, 0.0),
    "roll 0.05": (0.0, 0.0, 0.05, 0.05),
    "roll 0.1": (0.0, 0.0, 0.1, 0.1),
    "roll 0.2": (0.0, 0.0, 0.2, 0.2),
    "pitch 0.5": (0.5, 0.5, 0.0, 0.0),
    "knee 0.5": (0.5, 0.0, 0.0, 0.0),
    "ankle pitch 0.5": (0.0, 0.5, 0.0, 0.0),
}
"""Gains (knee, ankle pitch, hip roll, ankle roll) in ticks per ADC count; None: off."""
TINY = ("open loop", "ankle pitch 0.5")
"""``--tiny``: the open-loop fall and the set that walks (10 cycles only)."""


def load_fast(path: str | Path = FIXTURE):  # noqa: ANN201 - a MatrixGait
    """Pages 5-6 of the motion file, as ``evogait import FILE --pages 5-6`` imports them."""
    return motion_to_gait(read_motion(path), *PAGES, load_calibration(None))


def balance_of(gains: tuple[float, ...] | None) -> BalanceConfig:
    """The balance config of a gain set (None: off)."""
    if gains is None:
        return BalanceConfig()
    return BalanceConfig(enabled=True).with_gains(gains)


def play(sim: Simulator, gait, base: RobotParams, balance: BalanceConfig, **length) -> dict:  # noqa: ANN001
    """One rollout's metrics (``num_cycles=`` or ``duration_s=``), as ``simulate`` scores it."""
    sc = Scenario(robot=base, **length)
    (traj,) = run_balanced(sim, [gait], sc, balance)
    (scored,) = score_batch([traj], [gait], sc)
    return dict(scored.metrics)


def row(sim: Simulator, gait, base: RobotParams, name: str, tiny: bool = False) -> dict:  # noqa: ANN001
    """The table's columns for one gain set."""
    gains = GAIN_SETS[name]
    balance = balance_of(gains)
    period = float(gait.period_s)
    short = play(sim, gait, base, balance, num_cycles=STRIDES)
    out = {
        "gains": name,
        "knee_ankle_hip_roll": list(gains) if gains else None,
        "stood_10": not (short["fell"] or short["unstable"]),
        "time_to_fall_10_s": short["time_to_fall_s"],
        "dx10_m": short["dx_m"],
        "speed10_m_s": speed_m_s(short),
    }
    if not tiny:
        long = play(sim, gait, base, balance, duration_s=LONG_S)
        fall = long["time_to_fall_s"]
        out.update(
            cycles_of_20s=round(LONG_S / period),
            cycles_stood_20s=round(LONG_S / period) if fall is None else fall / period,
            dx20_m=long["dx_m"],
            dy20_m=long["dy_m"],
            heading20_deg=long["heading_change_deg"],
            speed20_m_s=speed_m_s(long),
        )
    return out


def table(rows: list[dict]) -> str:
    """The rows as a fixed-width text table."""
    w = max(len("gains (K,A,H,R)"), *(len(r["gains"]) for r in rows))
    lines = [
        f"{'gains (K,A,H,R)':<{w}}  {'10 cyc':>6}  {'stood/20 s':>10}  {'dx10 m':>6}  "
        f"{'v10 m/s':>7}  {'dx20 m':>6}  {'dy20 m':>7}  {'head deg':>8}"
    ]
    for r in rows:
        stood = "yes" if r["stood_10"] else "no"
        if "dx20_m" in r:
            c, n = r["cycles_stood_20s"], r["cycles_of_20s"]
            cyc = f"{c:.0f}/{n}" if c == n else f"{c:.1f}/{n}"
            tail = f"{r['dx20_m']:>+6.3f}  {r['dy20_m']:>+7.3f}  {r['heading20_deg']:>+8.1f}"
        else:
            cyc, tail = "-", f"{'-':>6}  {'-':>7}  {'-':>8}"
        lines.append(
            f"{r['gains']:<{w}}  {stood:>6}  {cyc:>10}  {r['dx10_m']:>+6.3f}  "
            f"{r['speed10_m_s']:>+7.3f}  {tail}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mtn", default=str(FIXTURE), help="motion file holding pages 5-6")
    ap.add_argument("--mass", type=float, default=1.7, help="robot mass in kg")
    ap.add_argument("--tiny", action="store_true", help="two gain sets, 10 cycles only")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        try:
            mass = check_mass_kg(args.mass)
        except ValueError as exc:
            raise InputError(f"--mass: {exc}, got {args.mass}") from None
        gait = load_fast(args.mtn)
        base = RobotParams(mass_kg=mass, name=gait.robot)
        names = TINY if args.tiny else tuple(GAIN_SETS)
        with Simulator(1) as sim:
            rows = [row(sim, gait, base, n, args.tiny) for n in names]
    except EvogaitError as exc:
        print(f"ceabot.py: error: {exc}", file=sys.stderr)
        return exc.exit_code
    if args.json:
        print(json.dumps(rows, allow_nan=False))
        return 0
    print(
        f"CEABOT fast walk (pages 5-6, {gait.period_s:.3f} s cycle) at {mass:g} kg, nominal "
        f"robot; {STRIDES} cycles and {LONG_S:g} s per gain set "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
