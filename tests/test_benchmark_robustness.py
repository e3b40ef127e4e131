"""benchmarks/robustness.py: the fast-vs-stock, open-vs-balance, default-vs-field table.

A tiny run (2 variants of 0.5 s, two gaits, both balance modes, both range sets) must
give the 2x2x2 rows in order, each row's numbers following from its own counts (Wilson
low, the heading fraction, the cycles of --duration); balance and the range set change
the rollouts, and the nominal robot is the same whatever the range set.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from evogait.robust.stats import wilson_interval

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/robustness.py"
STOCK = ROOT / "tests/data/stock_typea/typea_loops.mtn"
STOCK_PERIOD_S = 4 * 7 * 0.08 / 2.7  # stock forward loop, pages 36-39


def _run(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(SCRIPT), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_tiny_table_fast_stock_balance_ranges():
    proc = _run(
        "--trials", "2", "--duration", "0.5", "--workers", "2", "--balance", "--json",
        "--ranges", "default,field", "--gait", "fast=fast", "--gait", f"stock={STOCK}:36-39",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    keys = [(r["ranges"], r["balance"], r["gait"]) for r in rows]
    assert keys == [
        (rs, bal, g)
        for rs in ("default", "field")
        for bal in (False, True)
        for g in ("fast", "stock")
    ]
    for r in rows:
        assert r["trials"] == 2 and r["mass_kg"] == 1.7
        assert r["num_cycles"] == max(1, round(0.5 / r["period_s"]))
        assert math.isclose(r["success_rate"], r["survived"] / 2)
        assert r["success_ci95"] == list(wilson_interval(r["survived"], 2))
        assert math.isclose(r["heading_kept_frac"], r["heading_kept"] / 2)
        assert r["speed_p10_m_s"] <= r["speed_median_m_s"]
    stock = [r for r in rows if r["gait"] == "stock"]
    assert all(math.isclose(r["period_s"], STOCK_PERIOD_S) for r in stock)
    # Balance changes the rollouts; the range set changes the draws.
    by = {k: r for k, r in zip(keys, rows, strict=True)}
    assert (
        by[("default", False, "fast")]["dx_median_m"]
        != by[("default", True, "fast")]["dx_median_m"]
    )
    assert (
        by[("default", False, "fast")]["dx_median_m"] != by[("field", False, "fast")]["dx_median_m"]
    )
    # The unvaried robot does not depend on the range set.
    assert by[("default", False, "fast")]["nominal"] == by[("field", False, "fast")]["nominal"]


def test_bad_gait_name_is_one_line_exit_2():
    proc = _run("--trials", "1", "--cycles", "1", "--gait", "nameless")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--gait: expected NAME=SPEC" in proc.stderr


def test_balance_on_plays_the_gains_a_gait_file_carries(tmp_path):
    """A gait file's meta.balance gains are the row's (as simulate --balance takes them);
    a built-in gait carries none and plays the defaults; balance off plays none."""
    from evogait.balance import BalanceConfig

    doc = json.loads((ROOT / "src/evogait/gait/data/fast.json").read_text())
    doc["meta"]["balance"] = {"enabled": True, "knee": 0.3, "ankle_pitch": 0.25}
    own = tmp_path / "fast_gains.json"
    own.write_text(json.dumps(doc))
    proc = _run(
        "--trials", "1", "--duration", "0.3", "--workers", "1", "--balance", "both", "--json",
        "--gait", "fast=fast", "--gait", f"own={own}",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = {(r["gait"], r["balance"]): r for r in json.loads(proc.stdout)}
    d = BalanceConfig()
    assert rows["fast", True]["gains"] == [d.knee, d.ankle_pitch, d.hip_roll, d.ankle_roll]
    assert rows["own", True]["gains"] == [0.3, 0.25, d.hip_roll, d.ankle_roll]
    assert rows["own", False]["gains"] is None and rows["fast", False]["gains"] is None
    # The same gait, other gains: the nominal rollout differs.
    assert rows["own", True]["nominal"] != rows["fast", True]["nominal"]


def _module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_robustness", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _row(gait, ranges, median, p10, gains=None):
    return {"gait": gait, "ranges": ranges, "balance": gains is not None, "gains": gains,
            "speed_median_m_s": median, "speed_p10_m_s": p10, "survived": 9, "trials": 10,
            "mass_kg": 1.7}  # fmt: skip


def test_the_speeds_figure_draws_each_row_and_the_bars_against_the_reference(tmp_path):
    import matplotlib.pyplot as plt

    bench = _module()
    rows = [
        _row("fast", "default", 0.112, 0.096), _row("stock", "default", 0.088, 0.074),
        _row("fast", "field", 0.081, -0.011), _row("stock", "field", 0.085, 0.051),
        _row("stock", "field", 0.082, 0.004, gains=[0.1] * 4),  # balance: not the reference
    ]  # fmt: skip
    fig = bench.speeds_figure(rows, "stock")
    default, field = fig.axes[:2]
    assert [ax.get_title() for ax in (default, field)] == [
        "default ranges, 10 trials", "field ranges, 10 trials"
    ]  # fmt: skip
    points = [tuple(c.get_offsets()[0]) for c in field.collections if c.get_label() != "meets both"]
    cm = [(0.081 * 100, -0.011 * 100), (0.085 * 100, 0.051 * 100), (0.082 * 100, 0.004 * 100)]
    assert points == cm  # each row of the panel's ranges, in cm/s
    vertical, horizontal = field.get_lines()  # 1.5 x the open-loop stock row; its p10
    assert vertical.get_xdata()[0] == 1.5 * 0.085 * 100
    assert horizontal.get_ydata()[0] == 0.051 * 100
    assert default.get_lines()[0].get_xdata()[0] == 1.5 * 0.088 * 100
    plt.close(fig)
    png, svg = bench.plot(rows, tmp_path / "fig", "stock")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and svg.read_text().lstrip().startswith(
        "<?xml"
    )


def test_reference_needs_plot_and_a_row_of_that_name():
    for args, message in (
        (("--reference", "fast", "--gait", "fast=fast"), "give --plot DIR too"),
        (("--plot", "out", "--reference", "stock", "--gait", "fast=fast"), "no row named 'stock'"),
    ):
        proc = _run("--trials", "1", "--cycles", "1", *args)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert message in proc.stderr and proc.stdout == ""
