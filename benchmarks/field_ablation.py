"""What each part of the field ranges costs a gait: the field ranges with one part taken out.

A fast walk should keep, over 100 trials of the ``field`` ranges
(experiments/ranges/field.toml), a 10th-percentile speed at least the stock walk's. This
script finds which of the field ranges' parts cost each gait its speed: for every gait
and every row of ``ABLATIONS`` it plays the same ``--trials`` variants (seed ``--seed``)
of the field ranges with that part set back to the default ranges' value (for the
per-servo draws: every unit alike), open loop, and prints survival, median and p10 speed,
the share of trials that end within 15 degrees of their heading, and the change of the
median and p10 from the full field ranges' row. One row, ``latency common``, keeps the
field's latencies (17.4-50.2 ms) but draws one for all the servos instead of one per
servo: the difference between it and ``field`` is what the spread between units costs,
not the delay itself.

Every row draws its variants from the same seed, and every range takes its draw even when
narrowed (``robust.sampler``), so a row's trials are the full field rows' trials with only
the part taken out changed.

Measured 2026-12-24 on a shared 2-core CPU, ``python benchmarks/field_ablation.py
--trials 100 --duration 20 --gait fast=fast --gait
stock=tests/data/stock_typea/typea_loops.mtn:36-39``: the table is in docs/robustness.md,
section "What limits it".

Run: python benchmarks/field_ablation.py [--trials 100] [--duration 20] [--mass 1.7]
         [--seed 0] [--workers 2] [--only NAME,...] [--json] [GAIT ...] [--gait NAME=SPEC ...]
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

from evogait.cli.common import OneLineArgumentParser, argparse_number
from evogait.errors import EvogaitError, InputError
from evogait.robust import RandomiseConfig
from evogait.robust.config import resolve_ranges


def _sibling(name: str):  # noqa: ANN202 - a module
    """benchmarks/NAME.py as a module: the gait loading and rows of benchmarks/robustness.py."""
    spec = importlib.util.spec_from_file_location(
        f"_bench_{name}", Path(__file__).with_name(f"{name}.py")
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_bench = _sibling("robustness")

_DEFAULT = RandomiseConfig()
_FIELD = resolve_ranges("field")


def _default(*keys: str) -> dict:
    return {k: getattr(_DEFAULT, k) for k in keys}


ABLATIONS: dict[str, dict] = {
    "field": {},
    "servo latency": _default("servo_latency_s"),
    "latency common": {
        "latency_s": (
            _FIELD.latency_s[0] + _FIELD.servo_latency_s[0],
            _FIELD.latency_s[1] + _FIELD.servo_latency_s[1],
        ),
        **_default("servo_latency_s"),
    },
    "servo zero": _default("servo_zero_offset_ticks"),
    "servo stiffness": _default("servo_stiffness_scale"),
    "servo deadband+punch": _default("servo_deadband_ticks", "servo_punch_scale"),
    "all per-servo": _default(
        "servo_latency_s",
        "servo_zero_offset_ticks",
        "servo_stiffness_scale",
        "servo_deadband_ticks",
        "servo_punch_scale",
    ),  # fmt: skip
    "backlash": _default("backlash_rad"),
    "floor tilt": _default("floor_pitch_rad", "floor_roll_rad"),
    "start pose": _default("init_pose_noise_rad"),
    "battery": _default("supply_voltage_v"),
}
"""Row name -> the field ranges' values it replaces ("field": none, the full set)."""


def ranges_for(name: str) -> RandomiseConfig:
    """The field ranges with the part ``name`` taken out (``ABLATIONS``)."""
    return _FIELD.model_copy(update=ABLATIONS[name])


def chosen(text: str | None) -> list[str]:
    """``--only``: comma-separated row names (always with "field", the reference)."""
    if text is None:
        return list(ABLATIONS)
    names = [t.strip() for t in text.split(",")]
    unknown = [n for n in names if n not in ABLATIONS]
    if unknown:
        raise InputError(f"--only: unknown row {unknown[0]!r} (rows: {', '.join(ABLATIONS)})")
    return ["field", *[n for n in names if n != "field"]]


def measure(args) -> list[dict]:  # noqa: ANN001
    """benchmarks/robustness.py's row of every gait on every ablation's ranges (open loop),
    with the row's ``without`` and its changes against the gait's full field row."""
    args.cycles = None  # rollouts of --duration (robustness.py's cycles_for)
    names = chosen(args.only)
    rows = [
        {**_bench.row(spec, args, ranges_for(name), name=label, ranges_name="field"),
         "without": name}
        for label, spec in _bench.named_gaits(args.gaits, args.gait)
        for name in names
    ]  # fmt: skip
    for r in rows:  # changes against the same gait's full field row
        ref = next(x for x in rows if x["gait"] == r["gait"] and x["without"] == "field")
        r["median_change_m_s"] = r["speed_median_m_s"] - ref["speed_median_m_s"]
        r["p10_change_m_s"] = r["speed_p10_m_s"] - ref["speed_p10_m_s"]
    return rows


def table(rows: list[dict]) -> str:
    width = max(len(r["gait"]) for r in rows)
    lines = [f"{'gait':<{width}}  {'field without':<20}  survived  speed med  speed p10  "
             f"<15 deg  med change  p10 change",
             f"{'':<{width}}  {'':<20}            m/s        m/s                 m/s"
             "         m/s"]  # fmt: skip
    for r in rows:
        lines.append(
            f"{r['gait']:<{width}}  {r['without']:<20}  {r['survived']:>4}/{r['trials']:<4}  "
            f"{r['speed_median_m_s']:>+9.4f}  {r['speed_p10_m_s']:>+9.4f}  "
            f"{r['heading_kept_frac']:>6.0%}  {r['median_change_m_s']:>+10.4f}  "
            f"{r['p10_change_m_s']:>+10.4f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = OneLineArgumentParser(prog="field_ablation.py", description=__doc__.splitlines()[0])
    ap.add_argument(
        "gaits", nargs="*", metavar="GAIT", help="a built-in gait, a file or FILE.mtn:A-B"
    )
    ap.add_argument("--gait", action="append", default=[], metavar="NAME=SPEC")
    ap.add_argument("--trials", type=argparse_number(int, 1, 256), default=100)
    ap.add_argument("--duration", type=argparse_number(float, 0.1, 600), default=20.0)
    ap.add_argument("--mass", type=argparse_number(float, 0.1, 10), default=1.7)
    ap.add_argument("--seed", type=argparse_number(int, 0, 2**32 - 1), default=0)
    ap.add_argument("--workers", type=argparse_number(int, 1, 64), default=2)
    ap.add_argument("--only", help="comma-separated rows (field is always played)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    try:
        rows = measure(args)
    except EvogaitError as exc:
        print(f"field_ablation.py: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(rows, allow_nan=False) if args.json else table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
