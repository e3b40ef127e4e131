"""benchmarks/steering.py: the stock Type A fixture and a tiny run of the benchmark.

The fixture (tests/data/stock_typea/) must import to the six stock loops with the page
counts, periods, motors and compliance read from the stock file, its pages must be the
source's (their keyframes' SHA-256, computed from the full file), and a run with 2
variants of 2 s must give JSON whose numbers follow from its own per-trial values.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evogait.motionfile.read import read_motion
from evogait.motionfile.to_gait import motion_keyframes
from evogait.robust import RandomiseConfig

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks/steering.py"
_spec = importlib.util.spec_from_file_location("steering", SCRIPT)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

FIXTURE = ROOT / "tests/data/stock_typea/typea_loops.mtn"
# Read from BIO_PRM_HumanoidTypeA_en.mtn (cybercomgroup/Thesis_Bioloid@cebe066): each
# loop is 4 pages of 7 steps of 0.08 s at speed rate 2.7, so 28 keyframes in 0.8296 s.
NUM_KEYS = 4 * 7
PERIOD_S = 4 * 7 * 0.08 / 2.7
LEGS = tuple(range(9, 19))
MOTORS = {
    "forward": (1, 2, *LEGS),  # the arms swing; hip yaw 7/8 held
    "backward": (1, 2, *LEGS),
    "turn-left": (7, 8, *LEGS),  # hip yaw turns; the arms held
    "turn-right": (7, 8, *LEGS),
    "side-left": LEGS,
    "side-right": LEGS,
}
ANKLE_LEVEL = {"forward": 5, "backward": 5}  # level 6 on IDs 15-18 in the other loops
# SHA-256 (first 16 hex digits) of each page range's int64 keyframe poses (K x 26), as
# motion_keyframes reads them from the full stock file.
POSES_SHA = {
    (31, 31): "f4350ec4e8daab97",
    (36, 39): "071ec331fd30ba48",
    (48, 51): "20ad264903c1ae5b",
    (60, 63): "2d4459fa2da9fb1d",
    (72, 75): "bd5a8c7a51d8f36c",
    (84, 87): "508893c20aa36f21",
    (96, 99): "a7f773b7479d65ea",
}
WALK_READY = [235, 788, 279, 744, 462, 561, 358, 666, 507, 516, 341, 682, 240, 783, 647, 376]
WALK_READY += [507, 516]  # fact sheet section 7, IDs 1..18


def test_fixture_pages_are_the_stock_files():
    motion = read_motion(FIXTURE)
    assert len(motion.pages) == 100  # every page number kept; links up to page 100 resolve
    for (first, last), digest in POSES_SHA.items():
        poses, move_s, pause_s = motion_keyframes(motion, first, last)
        assert hashlib.sha256(poses.astype(np.int64).tobytes()).hexdigest()[:16] == digest
        assert not pause_s.any()
    ready = motion.pages[30]
    assert ready.name == "Walk Ready" and ready.poses[0, 1:19].tolist() == WALK_READY
    names = [motion.pages[first - 1].name for first, _ in bench.STOCK_LOOPS.values()]
    assert names == ["F_M_L", "B_M_L", "LT_M_L", "RT_M_L", "L_M_L", "R_M_L"]


def test_fixture_imports_to_the_six_stock_loops():
    gaits = bench.stock_gaits(FIXTURE)
    assert list(gaits) == list(MOTORS)
    for name, gait in gaits.items():
        assert gait.num_timestamps == NUM_KEYS
        assert gait.period_s == pytest.approx(PERIOD_S, abs=1e-12)
        assert gait.motor_ids == MOTORS[name]
        ankle = 2 ** ANKLE_LEVEL.get(name, 6)
        expected = {1: 128, 2: 128, **{i: 32 for i in range(3, 15)}}
        assert gait.compliance == {**expected, **{i: ankle for i in range(15, 19)}}


def test_evogait_import_makes_the_same_gait(tmp_path):
    # The benchmark's gaits are what `evogait import FILE --pages A-B` writes.
    out = tmp_path / "backward.json"
    cmd = [sys.executable, "-m", "evogait.cli", "import", str(FIXTURE), "--pages", "48-51"]
    proc = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    from evogait.gait import load_gait_file

    cli, lib = load_gait_file(out), bench.stock_gaits(FIXTURE)["backward"]
    assert np.array_equal(cli.table, lib.table) and cli.period_s == lib.period_s
    assert cli.motor_ids == lib.motor_ids and cli.compliance == lib.compliance


TINY = ["--trials", "2", "--duration", "2", "--workers", "2", "--json"]
TINY += ["--gait", "fast=fast", "--bar", "fast=forward", "--bar", "fast=side-left"]


@pytest.fixture(scope="module")
def tiny() -> dict:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), *TINY], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def wilson_lo(k: int, n: int, z: float = 1.959963984540054) -> float:
    """Lower Wilson bound by hand: (p + z^2/2n - z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    p = k / n
    root = math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, (p + z * z / (2 * n) - z * root) / (1 + z * z / n))


def test_tiny_run_numbers_follow_from_its_trials(tiny):
    rows = tiny["gaits"]
    assert list(rows) == [*bench.STOCK_LOOPS, "fast"]
    assert tiny["settings"]["trials"] == 2 and tiny["settings"]["duration_s"] == 2.0
    for row in rows.values():
        v, trials = row["variants"], row["per_trial"]
        assert v["trials"] == len(trials) == 2
        assert v["survived"] == sum(o["survived"] for o in trials)
        assert 0.0 <= v["survival"] <= 1.0 and v["survival"] == v["survived"] / 2
        lo, hi = v["survival_ci95"]
        assert v["survival_wilson_lo"] == lo == pytest.approx(wilson_lo(v["survived"], 2))
        assert lo <= v["survival"] <= hi
        assert lo < v["survival"] if v["survived"] else lo == 0.0  # below the rate if k > 0
        for o in [*trials, row["nominal"]]:
            t = o["time_s"]
            assert 0 < t <= 2.0 + 1e-9
            assert o["dx_speed_m_s"] == pytest.approx(o["dx_m"] / t, rel=1e-12)
            assert o["dy_speed_m_s"] == pytest.approx(o["dy_m"] / t, rel=1e-12)
            assert o["turn_rate_deg_s"] == pytest.approx(o["heading_change_deg"] / t, rel=1e-12)
        for key, median in v["median"].items():
            assert math.isfinite(median)
            assert median == pytest.approx(float(np.median([o[key] for o in trials])))
    # The stock turns turn their way, on the nominal robot and the variants alike.
    for name, sign in (("turn-left", 1), ("turn-right", -1)):
        assert sign * rows[name]["nominal"]["turn_rate_deg_s"] > 20
        assert sign * rows[name]["variants"]["median"]["turn_rate_deg_s"] > 20


def test_tiny_run_bar_checks(tiny):
    rows = tiny["gaits"]
    forward, side = tiny["bars"]
    ours = rows["fast"]["variants"]
    assert (forward["gait"], forward["loop"], side["loop"]) == ("fast", "forward", "side-left")
    assert forward["target"] == rows["forward"]["variants"]["median"]["dx_speed_m_s"]
    assert forward["median_ok"] == (ours["median"]["dx_speed_m_s"] >= forward["target"])
    assert side["target"] == bench.SIDE_SPEED_BAR_M_S
    side_ok = ours["median"]["dy_speed_m_s"] >= 0.02
    assert side["median_ok"] == (side_ok and ours["median"]["abs_heading_change_deg"] < 20)
    for bar in (forward, side):
        assert bar["survival_ok"] == (ours["survival"] >= 0.95)
        assert bar["passed"] == (bar["median_ok"] and bar["survival_ok"])


def test_text_table_has_a_row_per_gait_within_100_columns(tiny):
    lines = bench.table(tiny["gaits"]).splitlines()
    assert max(map(len, lines)) <= 100
    assert [line.split()[0] for line in lines[3:]] == list(tiny["gaits"])
    # name, nominal (stood, 4 numbers), '|', variants (k/n, Wilson lo, 4 medians)
    fast = lines[3 + list(tiny["gaits"]).index("fast")].split()
    v = tiny["gaits"]["fast"]["variants"]
    assert fast[6:9] == ["|", f"{v['survived']}/2", f"{v['survival_wilson_lo']:.3f}"]
    assert fast[9] == f"{v['median']['dx_speed_m_s']:+.4f}"
    assert len(bench.bar_lines(tiny["bars"]).splitlines()) == 2


def test_worker_count_changes_no_number(tiny):
    gait = bench.stock_gaits(FIXTURE)["turn-left"]
    rows = bench.measure({"turn-left": gait}, 2, 1.7, 2.0, RandomiseConfig(), 0, num_workers=1)
    assert json.loads(json.dumps(rows["turn-left"])) == tiny["gaits"]["turn-left"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--trials", "nan"], "--trials"),
        (["--trials", "0"], "--trials"),
        (["--duration", "inf"], "--duration"),
        (["--gait", "nonsense"], "NAME=VALUE"),
        (["--gait", "forward=fast"], "taken"),
        (["--gait", "x=/no/such/gait.json"], "no such gait file"),
        (["--bar", "x=forward"], "no gait 'x'"),
        (["--gait", "f=fast", "--bar", "f=spin"], "no stock loop 'spin'"),
        (["--mtn", "/no/such.mtn"], "cannot read motion file"),
        (["--mass", "-1"], "--mass"),
    ],
)
def test_bad_input_is_one_line_and_status_2(argv, needle, capsys):
    try:
        rc = bench.main(argv)
    except SystemExit as exc:  # argparse's own checks
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("steering.py: error: ") and needle in err


def _rows(dx: float, dy: float, heading: float, survival: float = 1.0) -> dict:
    """Hand-built rows of ``measure``: gait 'ours' with these medians, stock forward
    at 0.08 m/s."""

    def variants(dx: float, dy: float, heading: float, survival: float) -> dict:
        keys = dict(dx_speed_m_s=dx, dy_speed_m_s=dy, abs_heading_change_deg=abs(heading))
        return {"median": keys | {"turn_rate_deg_s": heading / 30}, "survival": survival}

    return {
        "ours": {"variants": variants(dx, dy, heading, survival)},
        "forward": {"variants": variants(0.08, 0.0, 0.0, 1.0)},
    }


@pytest.mark.parametrize(
    ("loop", "rows", "failed", "shown"),
    [
        # heading only: 3 cm/s sideways (over the 2) while turning 42 deg
        ("side-left", _rows(0.0, 0.03, 42.0), ["heading"], "+0.02: ok; median |heading| 42.0 "
         "deg vs < 20: too large"),
        # speed only: 1 cm/s sideways, 5 deg of turn
        ("side-left", _rows(0.0, 0.01, 5.0), ["speed"], "+0.02: short; median |heading| 5.0 "
         "deg vs < 20: ok"),
        ("side-right", _rows(0.0, -0.03, -30.0), ["heading"], "-0.02: ok; median |heading| 30.0"),
        ("side-right", _rows(0.0, -0.01, 0.0), ["speed"], "-0.02: short; median |heading| 0.0"),
        ("side-left", _rows(0.0, 0.01, 42.0, 0.5), ["speed", "heading", "survival"], "50% < 95%"),
        ("side-left", _rows(0.0, 0.03, 19.9), [], "ok; median |heading| 19.9 deg vs < 20: ok"),
        ("forward", _rows(0.07, 0.0, 90.0), ["speed"], "+0.07 vs +0.08: short; survival 100%"),
        ("forward", _rows(0.09, 0.0, 90.0), [], "+0.09 vs +0.08: ok; survival 100% >= 95%)"),
    ],
)  # fmt: skip
def test_a_failed_bar_names_the_criterion_it_failed_on(loop, rows, failed, shown):
    bar = bench.bar_check("ours", loop, rows)
    assert bar["failed"] == failed and bar["passed"] == (not failed)
    assert bar["median_ok"] == (bar["speed_ok"] and bar["heading_ok"])
    line = bench.bar_lines([bar])
    verdict = "PASS" if not failed else "FAIL on " + ", ".join(failed)
    assert line.startswith(f"bar ours vs stock {loop}: {verdict} (median "), line
    assert shown in line, line
    assert ("heading" in line) == loop.startswith("side-")
