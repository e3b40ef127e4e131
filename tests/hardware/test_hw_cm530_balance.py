"""The gyro balance in the CM-530 programs: off, they are today's programs byte for byte;
on, run on the host against the bus double (dxl_double.c) and a scripted GS-12
(adc_double.c), the gait and the steering program add to each goal exactly the offsets
of the Python law (balance.law) on the same readings (a simulated walk of `fast` at
1.7 kg, a synthetic sequence that saturates and hits the offset limit), clamp after
adding, calibrate from 10 readings 128 ms apart and say when no gyro is fitted; both
build for the Cortex-M3."""

from __future__ import annotations

import difflib
import hashlib
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cm530_build import ARM_CC, HERE, HOST_CC, HOST_FLAGS, build_host, run_program, sync_writes
from hw_helpers import small_gait

from evogait.balance import BALANCE_IDS, BalanceConfig, LawState, rest_value, step
from evogait.balance.loop import BalancedGait, BalanceLoop, chunk_steps
from evogait.cli import main
from evogait.cm530.gait_program import (
    BALANCE_FILES,
    BALANCE_LINE,
    NO_PC_GYRO,
    PROJECT_FILES,
    cm530_project_files,
    write_cm530_project,
)
from evogait.cm530.steer_program import (
    cm530_set_project_files,
    steer_tables,
    write_cm530_set_project,
)
from evogait.gait import load_gait, save_gait
from evogait.robot.bioloid_a.constants import READY_POSE_TICKS
from evogait.robot.params import RobotParams
from evogait.sim.gyro import CALIBRATION_READINGS, Gyro
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario
from evogait.sim.servo import control_period
from evogait.steer.gaitset import BUILTIN_ROLES, GaitSet, builtin_set
from evogait.steer.pieces import PIECES
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import RAMP_SETTLE_MS, make_plan, ramp_duration_ms

ON = BalanceConfig(enabled=True)
COLS = np.asarray(BALANCE_IDS) - 1  # sync write groups are IDs 1..18 in order
WRAP = "-Wl,--wrap=mDelay,--wrap=board_start_pressed,--wrap=dxl_get_result"
needs_cc = pytest.mark.skipif(HOST_CC is None, reason="no host C compiler (cc)")

# sha256 (first 16 hex digits) of every file exported before the gyro balance existed
# (commit 18a3342): `fast` with the default calibration of then (THEN), and the builtin
# steering set.
THEN = Calibration(speed_cap=300)
"""The default calibration of 18a3342 (speed cap 300), pinned: today's default may differ."""
OLD = Path(__file__).resolve().parents[1] / "data" / "old_builtins"
"""The built-in gaits of then (fast, backward, sidesteps), since replaced."""
TODAY_GAIT = {
    "Makefile": "0896fe9e8cbbd72f", "README.md": "71a4c75d9fff7c0f",
    "board.h": "27a923bb65ff3274", "board_cm530.c": "7f7750bf8636317e",
    "cm530.ld": "a50a2bbd27c30e9d", "dxl_api.h": "8bfec292b6e23379",
    "gait_main.c": "fe1ef619ebdb7d54", "gait_table.h": "8df41bf0c7b0a5f9",
    "startup_cm530.c": "d3ee86a06027352b",
}  # fmt: skip
TODAY_STEER = {
    "Makefile": "429ecd3ef48ab322", "README.md": "98db5cfd4ebaec50",
    "board.h": "27a923bb65ff3274", "board_cm530.c": "7f7750bf8636317e",
    "cm530.ld": "a50a2bbd27c30e9d", "dxl_api.h": "8bfec292b6e23379",
    "rc100_api.h": "eea8405be36e5147", "startup_cm530.c": "d3ee86a06027352b",
    "steer_main.c": "bf0f17f44412ce90", "steer_table.h": "dffebb4a02a817f8",
    "zgb_hal_cm530.c": "a103f4b164375b25",
}  # fmt: skip


def digests(files: dict[str, str]) -> dict[str, str]:
    return {n: hashlib.sha256(t.encode()).hexdigest()[:16] for n, t in files.items()}


def law_offsets(readings, rest, cfg: BalanceConfig) -> np.ndarray:
    """(n + 1, 8): the offsets the Python law gives row k of a walk, from readings 0..k-1
    (row 0 has none)."""
    state, out = LawState(), [(0,) * len(BALANCE_IDS)]
    for r in readings:
        state, o = step(state, (int(r[0]), int(r[1])), rest, cfg.fixed())
        out.append(o)
    return np.asarray(out)


def run_with_gyro(exe: Path, tmp_path: Path, readings, **env: str):
    """Run a program with the scripted gyro: (exit code, call log, gyro log)."""
    script = tmp_path / "adc.txt"
    script.write_text("".join(f"{a} {b}\n" for a, b in readings))
    log = tmp_path / "adc.log"
    rc, calls = run_program(exe, tmp_path, ADC_READINGS=str(script), ADC_LOG=str(log), **env)
    return rc, calls, [line.split() for line in log.read_text().splitlines()]


def said(calls) -> str:
    """Everything the program printed, as one string."""
    return "".join(" ".join(c[1:]) for c in calls if c[0] == "print")


def goals(calls) -> np.ndarray:
    """(num syncs, 18) goal positions of every sync write."""
    return np.stack([s[:, 1] for s in sync_writes(calls)])


def build_gait(folder: Path, exe: Path, cycles: int) -> Path:
    extra = [folder / "balance.c", HERE / "adc_double.c"]
    return build_host(folder / "gait_main.c", [folder], exe, cycles, extra=extra)


def build_steer(folder: Path, exe: Path) -> Path:
    subprocess.run(
        [HOST_CC, *HOST_FLAGS, "-DSTEER_WAIT_FOR_START=0", f"-I{folder}", "-x", "c",
         str(folder / "steer_main.c"), "-x", "none", str(folder / "balance.c"),
         str(HERE / "dxl_double.c"), str(HERE / "rc100_double.c"), str(HERE / "adc_double.c"),
         WRAP, "-o", str(exe)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return exe


# ------------------------------------------------------------------ the exported files
def old_builtin_set() -> GaitSet:
    """The built-in steering set of the pinned programs (tests/data/old_builtins: the
    gaits since replaced, with the turns that were not)."""
    gaits = {role: load_gait(str(OLD / f"{name}.json")) if (OLD / f"{name}.json").is_file()
             else load_gait(name) for role, name in BUILTIN_ROLES.items()}  # fmt: skip
    labels = {role: f"built-in {name}" for role, name in BUILTIN_ROLES.items()}
    return GaitSet(gaits, labels, name="builtin")


def test_balance_off_is_todays_program_byte_for_byte(tmp_path):
    plan = make_plan(load_gait(str(OLD / "fast.json")), THEN)
    for balance in (None, BalanceConfig(), BalanceConfig(knee=3.0, limit_ticks=7)):
        assert digests(cm530_project_files(plan, "fast", balance)) == TODAY_GAIT
    tables = steer_tables(old_builtin_set(), THEN)
    assert digests(cm530_set_project_files(tables)) == TODAY_STEER
    assert digests(cm530_set_project_files(tables, BalanceConfig())) == TODAY_STEER
    # the command line (today's default calibration): no --balance, --balance off, a gait
    # file whose meta.balance is off: the program without balance
    plain = digests(cm530_project_files(make_plan(load_gait("fast"), Calibration()), "fast"))
    path = tmp_path / "fast.json"
    save_gait(load_gait("fast"), path, meta={"balance": {"enabled": False, "knee": 2.0}})
    for k, args in enumerate([["fast"], ["fast", "--balance", "off"], [str(path)]]):
        out = tmp_path / f"fw{k}"
        assert main(["export", *args, "--format", "cm530-c", "--out", str(out)]) == 0
        assert digests({p.name: p.read_text() for p in out.iterdir()}) == plain, k


def test_balance_on_adds_the_law_files_and_lines_and_its_constants():
    cfg = BalanceConfig(enabled=True, knee=0.3, ankle_pitch=-1.5, hip_roll=0.0, ankle_roll=8.0,
                        filter=0.3, limit_ticks=25)  # fmt: skip
    plan = make_plan(load_gait("fast"), Calibration())
    on, off = cm530_project_files(plan, "fast", cfg), cm530_project_files(plan, "fast")
    assert list(on) == list(PROJECT_FILES + BALANCE_FILES)
    # The programs differ only by whole added lines, each a balance line.
    for name in ("gait_main.c", "Makefile"):
        diff = [d for d in difflib.ndiff(off[name].splitlines(), on[name].splitlines())
                if d[0] in "+-?"]  # fmt: skip
        assert diff and all(d.startswith("+ ") and BALANCE_LINE.search(d) for d in diff), name
    assert on["gait_table.h"] == off["gait_table.h"] and on["board_cm530.c"] == off["board_cm530.c"]
    header = on["balance_gains.h"]

    def define(name: str) -> str:
        return re.search(rf"^#define {name} (.+?)(\s*/\*.*)?$", header, re.M)[1]

    # 0.3 * 256 = 76.8 -> 77; -1.5 -> -384; 8 -> 2048; filter 0.3 -> 76.8 -> 77
    assert [define(f"BALANCE_GAIN_{n}_Q") for n in ("KNEE", "ANKLE_PITCH", "HIP_ROLL", "ANKLE_ROLL")
            ] == ["77", "-384", "0", "2048"]  # fmt: skip
    assert define("BALANCE_FILTER_Q") == "77" and define("BALANCE_LIMIT_TICKS") == "25"
    assert define("BALANCE_SERVO_IDS") == "{9, 10, 13, 14, 15, 16, 17, 18}"
    assert define("BALANCE_SERVO_CHANNELS") == "{1, 1, 0, 0, 0, 0, 1, 1}"
    assert define("BALANCE_SERVO_SIGNS") == "{1, 1, -1, 1, -1, 1, -1, -1}"
    assert (define("BALANCE_REST_MIN"), define("BALANCE_REST_MAX")) == ("230", "270")
    assert define("BALANCE_CALIBRATION_READINGS") == str(CALIBRATION_READINGS) == "10"
    assert define("BALANCE_CALIBRATION_MS") == "128"
    # The README says what it does, and plainly that `play` cannot read the gyro.
    readme = " ".join(on["README.md"].split())
    assert " ".join(NO_PC_GYRO.split()) in readme and "## Gyro balance" in readme
    assert "gains 0.3/-1.5/0/8 ticks per ADC count" in readme and "X output to port 3" in readme
    assert "the simulator's control period for this gait" in readme
    assert "## Gyro balance" not in off["README.md"]


# ------------------------------------------------------------- the gait program, on host
@pytest.fixture(scope="module")
def walk():
    """A simulated walk of `fast` at 1.7 kg with the balance closed around the gyro: the
    start-up readings, the rest, one reading per control period and the offsets played."""
    gait, params = load_gait("fast"), RobotParams(mass_kg=1.7)
    step_s = control_period(gait.period_s, params.servo.control_period_s)
    wrapped = BalancedGait(gait, step_s, params.spec)
    loop = BalanceLoop([wrapped], ON.fixed(), [Gyro(params.disturbance.seed, params.sim_dt)],
                       params.sim_dt)  # fmt: skip
    scenario = Scenario(robot=params, duration_s=2 * gait.period_s + step_s / 2,
                        chunk_s=chunk_steps(step_s, params.sim_dt) * params.sim_dt)  # fmt: skip
    with Simulator(1) as sim:
        (traj,) = sim.run([wrapped], scenario, on_chunk=loop, chunk_sensors=("torso_gyro",))
    assert not traj.unstable
    # Gyro.calibrate's readings: the same unit's first 10 readings at rest
    unit = Gyro(params.disturbance.seed, params.sim_dt)
    start = [unit.counts(np.zeros(2)) for _ in range(CALIBRATION_READINGS)]
    rest = loop.rest[0]
    assert (rest_value([r[0] for r in start]), rest_value([r[1] for r in start])) == rest
    return start, rest, loop.readings[0], np.asarray(wrapped.offsets)


@needs_cc
def test_the_gait_program_adds_the_laws_offsets_of_a_simulated_walk(tmp_path, walk):
    start, rest, readings, sim_offsets = walk
    plan = make_plan(load_gait("fast"), Calibration())
    folder = write_cm530_project(plan, tmp_path / "fw", gait_name="fast", balance=ON)
    exe = build_gait(folder, tmp_path / "gait_host", cycles=2)
    rc, calls, adc = run_with_gyro(exe, tmp_path, start + readings)
    assert rc == 0 and calls[-1] == ["halt", "0"]
    sent = goals(calls)
    assert (sent[0] == plan.start_pose).all()  # the ramp: no offsets
    rows = sent[1:]
    n = len(rows)
    assert n == 2 * plan.num_steps == 50  # fast: 0.605 s a cycle, 25 steps of 24 ms
    table = plan.ticks[np.arange(n) % plan.num_steps]
    added = rows - table
    expected = law_offsets(readings[: n - 1], rest, ON)
    assert (added[:, COLS] == expected).all()  # integer for integer, row by row
    assert (expected == sim_offsets[:n]).all()  # ... and what the simulator played
    assert not np.delete(added, COLS, axis=1).any()
    # The walk moves the law (the default gains, 0.1, stay under the 40-tick limit here;
    # the limit itself is the synthetic test's).
    assert 0 < np.abs(expected).max() <= ON.limit_ticks
    # one pair of readings after each row (ports 3 then 4), after the 10 start-up pairs
    reads = [r[1:] for r in adc if r[0] == "read"]
    assert len(reads) == 2 * (CALIBRATION_READINGS + n) and reads[0] == ["3", str(start[0][0])]
    assert [r[0] for r in reads] == ["3", "4"] * (CALIBRATION_READINGS + n)
    assert f"gyro: rest {rest[0]} {rest[1]}; balance on" in said(calls)
    assert ["led", "1"] in adc


@needs_cc
def test_saturated_rates_hit_the_offset_limit_and_the_clamp_comes_after(tmp_path):
    gait = small_gait(amplitude=12.0)
    plan0 = make_plan(gait, Calibration(), speed=200)
    # servo 13's lower limit 4 ticks under its lowest goal: a -30 offset is cut there
    lower = list(Calibration().lower)
    lower[12] = int(plan0.ticks[:, 12].min()) - 4
    cal = Calibration(lower=tuple(lower))
    plan = make_plan(gait, cal, speed=200)
    cfg = BalanceConfig(enabled=True, knee=2.0, ankle_pitch=-0.75, hip_roll=1.0, ankle_roll=8.0,
                        filter=0.3, limit_ticks=30)  # fmt: skip
    folder = write_cm530_project(plan, tmp_path / "fw", gait_name="small", balance=cfg)
    exe = build_gait(folder, tmp_path / "gait_host", cycles=6)
    rng = np.random.default_rng(5)
    start = [(249, 250)] * 9 + [(258, 252)]  # rest 2499 // 10 = 249, 2502 // 10 = 250
    n = 6 * plan.num_steps
    readings = np.stack([250 + rng.integers(-40, 41, n), 250 + rng.integers(-40, 41, n)], 1)
    readings[10:25] = (1023, 0)  # saturated both ways
    readings[30:35] = (0, 1023)
    readings = [tuple(map(int, r)) for r in readings]
    rc, calls, _ = run_with_gyro(exe, tmp_path, start + readings)
    assert rc == 0 and "gyro: rest 249 250; balance on" in said(calls)
    rows = goals(calls)[1:]
    table = plan.ticks[np.arange(n) % plan.num_steps]
    expected = np.zeros_like(table)
    expected[:, COLS] = law_offsets(readings[: n - 1], (249, 250), cfg)
    assert (np.abs(expected) == 30).sum() > 100  # the limit, on every servo
    assert set(np.unique(np.abs(expected[12:25, COLS]))) == {30}
    # each goal is the table's plus the offset, then clamped into the calibration limits
    assert (rows == np.clip(table + expected, cal.lower, cal.upper)).all()
    cut = table[:, 12] + expected[:, 12] < lower[12]
    assert cut.sum() >= 5 and (rows[cut, 12] == lower[12]).all()
    assert (rows >= np.asarray(cal.lower)).all() and (rows <= np.asarray(cal.upper)).all()


@needs_cc
@pytest.mark.parametrize(
    ("start", "rest"),
    [([(229, 250)] * 10, "229 250"), ([(250, 271)] * 10, "250 271"),
     ([(230, 270)] * 9 + [(229, 279)], "229 270")],  # 2299 // 10, 2709 // 10
    ids=["pitch-low", "roll-high", "mean"],
)  # fmt: skip
def test_no_gyro_means_no_offsets_and_the_program_says_so(tmp_path, start, rest):
    plan = make_plan(small_gait(), Calibration(), speed=200)
    folder = write_cm530_project(plan, tmp_path / "fw", gait_name="small", balance=ON)
    exe = build_gait(folder, tmp_path / "gait_host", cycles=2)
    rc, calls, adc = run_with_gyro(exe, tmp_path, start + [(400, 100)] * 30)
    assert rc == 0
    assert (goals(calls)[1:] == np.vstack([plan.ticks] * 2)).all()  # the table as it is
    assert f"no gyro: rest {rest} (a fitted GS-12 rests at 230..270); balance off" in said(calls)
    assert ["led", "0"] in adc and ["led", "1"] not in adc
    assert sum(r[0] == "read" for r in adc) == 2 * CALIBRATION_READINGS  # none while walking


@needs_cc
def test_calibration_by_hand_and_a_failed_read_turns_balance_off(tmp_path):
    plan = make_plan(small_gait(), Calibration(), speed=200)
    cfg = BalanceConfig(enabled=True, knee=1.0, ankle_pitch=0.5, hip_roll=0.25, ankle_roll=1.0,
                        filter=1.0, limit_ticks=255)  # fmt: skip
    folder = write_cm530_project(plan, tmp_path / "fw", gait_name="small", balance=cfg)
    exe = build_gait(folder, tmp_path / "gait_host", cycles=2)
    # 10 readings: pitch 250 x 5 + 252 x 5 = 2510 -> 251; roll 240..249 = 2445 -> 244
    start = [(250 if k < 5 else 252, 240 + k) for k in range(10)]
    # then pitch 261 (+10), roll 236 (-8): unfiltered, every row from the second on gets
    # knees -10/+10 (signs -1/+1), ankle pitch -5/+5 (0.5 x 10), hip roll 0.25 x -8 = -2
    # (sign +1), ankle roll -(-8) = +8 (sign -1)
    walk = [(261, 236)] * 12 + [(-1, 236)] + [(261, 236)] * 20
    rc, calls, adc = run_with_gyro(exe, tmp_path, start + walk)
    assert rc == 0 and "gyro: rest 251 244; balance on" in said(calls)
    delays = [int(c[1]) for c in calls if c[0] == "delay"]
    ramp = delays[0]
    assert delays[1:11] == [128] * 10 and delays[11:] == plan.delays_ms.tolist() * 2
    assert ramp == ramp_duration_ms(np.full(18, 512), plan.start_pose, 60) + RAMP_SETTLE_MS
    rows = goals(calls)[1:]
    added = rows - np.vstack([plan.ticks] * 2)
    by_hand = dict(zip(BALANCE_IDS, (-2, -2, -10, 10, -5, 5, 8, 8), strict=True))
    want = np.zeros(18, dtype=int)
    for sid, value in by_hand.items():
        want[sid - 1] = value
    assert not added[0].any() and (added[1:13] == want).all()
    # the 13th reading fails: balance off from the next row, and the terminal says so
    assert not added[13:].any() and "gyro read failed; balance off" in said(calls)
    assert adc[-1] == ["led", "0"]


# --------------------------------------------------------- the steering program, on host
@needs_cc
def test_the_steering_program_balances_fade_in_loop_fade_out_only(tmp_path):
    gaits = builtin_set()
    cfg = BalanceConfig(  # gains strong enough for these readings to reach the limit
        enabled=True, knee=0.5, ankle_pitch=0.5, hip_roll=0.25, ankle_roll=0.5,
        filter=0.75, limit_ticks=20,
    )  # fmt: skip
    tables = steer_tables(gaits, Calibration())
    folder, summary = write_cm530_set_project(
        gaits, Calibration(), tmp_path / "fw", speed=None, step_ms=None, force=False, balance=cfg
    )
    assert summary.endswith(f"gyro balance on; see {folder}/README.md")
    assert set(BALANCE_FILES) <= {p.name for p in folder.iterdir()}
    readme = " ".join((folder / "README.md").read_text().split())
    assert " ".join(NO_PC_GYRO.split()) in readme
    exe = build_steer(folder, tmp_path / "steer_host")

    def ms(role, *pieces):
        return sum(int(tables.piece(role, p)[1].sum()) for p in pieces)

    # forward one loop, then turn left one loop, then release (times as in test_hw_cm530_set)
    ramp = ramp_duration_ms(np.full(18, 512), np.asarray(READY_POSE_TICKS), 60) + RAMP_SETTLE_MS
    fwd = ramp + 10 * 128 + 200  # the start-up readings come after the ramp
    tl = fwd + ms("forward", *PIECES)
    end = tl + ms("turn-left", *PIECES)
    at = {fwd: 1, tl - ms("forward", "fade_out", "exit") - 100: 4,
          end - ms("turn-left", "fade_out", "exit") - 100: 0}  # fmt: skip
    script = ",".join(f"{t}:{v}" for t, v in sorted(at.items()))
    rng = np.random.default_rng(9)
    start = [(245, 255)] * 10
    readings = [(int(a), int(b)) for a, b in 250 + rng.integers(-60, 61, (400, 2))]
    rc, calls, adc = run_with_gyro(
        exe, tmp_path, start + readings, RC100_SCRIPT=f"0:0,{script}", RC100_STOP_MS=str(end + 500)
    )
    assert rc == 0 and "gyro: rest 245 255; balance on" in said(calls)
    rows = goals(calls)[1:]
    # expected: each walk's pieces; the law afresh from its fade in, reading after each
    # row of fade in, loop and fade out
    want, used, largest = [], 0, 0
    for role in ("forward", "turn-left"):
        pieces = {p: tables.piece(role, p)[0] for p in PIECES}
        walking = len(pieces["fade_in"]) + len(pieces["loop"]) + len(pieces["fade_out"])
        offsets = law_offsets(readings[used : used + walking - 1], (245, 255), cfg)
        used += walking
        largest = max(largest, int(np.abs(offsets).max()))
        k = 0
        for piece in PIECES:
            for row in pieces[piece]:
                goal = row.copy()
                if piece in ("fade_in", "loop", "fade_out"):
                    goal[COLS] = goal[COLS] + offsets[k]
                    k += 1
                want.append(np.clip(goal, Calibration().lower, Calibration().upper))
    want.append(np.asarray(READY_POSE_TICKS))  # released: the ready pose, as it is
    assert rows.shape == (len(want), 18) and (rows == np.stack(want)).all()
    assert sum(r[0] == "read" for r in adc) == 2 * (CALIBRATION_READINGS + used)
    assert largest == 20  # the limit


# --------------------------------------------------------------------- command line
def test_export_balance_on_the_command_line(tmp_path, capsys):
    def export(*args: str) -> tuple[int, str, str]:
        code = main(["export", *args])
        out, err = capsys.readouterr()
        return code, out, err

    code, out, _ = export("fast", "--format", "cm530-c", "--out", str(tmp_path / "a"), "--balance")
    assert code == 0 and "gyro balance on, gains 0.1/0.1/0.1/0.1, limit 40 ticks" in out
    assert (tmp_path / "a" / "balance.c").exists()
    # a gait file's meta.balance is used unless --balance says otherwise
    path = tmp_path / "g.json"
    save_gait(load_gait("fast"), path, meta={"balance": {"enabled": True, "knee": 0.25}})
    code, out, _ = export(str(path), "--format", "cm530-c", "--out", str(tmp_path / "b"))
    assert code == 0 and "gains 0.25/0.1/0.1/0.1" in out
    assert "#define BALANCE_GAIN_KNEE_Q 64" in (tmp_path / "b" / "balance_gains.h").read_text()
    code, out, _ = export(
        str(path), "--format", "cm530-c", "--out", str(tmp_path / "c"), "--balance", "off"
    )
    assert code == 0 and "gyro balance" not in out and not (tmp_path / "c" / "balance.c").exists()
    code, out, _ = export(
        "--set", "builtin", "--format", "cm530-c", "--out", str(tmp_path / "s"), "--balance",
        "knee=1,limit_ticks=12",
    )  # fmt: skip
    assert code == 0 and "gyro balance on" in out
    header = (tmp_path / "s" / "balance_gains.h").read_text()
    assert "BALANCE_GAIN_KNEE_Q 256" in header and "BALANCE_LIMIT_TICKS 12 " in header
    code, _, err = export(
        "fast", "--format", "cm530-c", "--out", str(tmp_path / "d"), "--balance", "--step-ms", "30"
    )
    assert code == 0 and "warning: --balance: the law steps once per row" in err
    # bad uses: one line, exit 2, nothing written
    for args, message in [
        (["fast", "--format", "mtn", "--out", str(tmp_path / "x.mtn"), "--balance"],
         "--balance applies to --format cm530-c only"),
        (["--set", "builtin", "--format", "mtn-set", "--base", str(tmp_path / "no.mtn"),
          "--out", str(tmp_path / "y.mtn"), "--balance", "on"],
         "--balance applies to --format cm530-c only"),
        (["fast", "--format", "cm530-c", "--out", str(tmp_path / "z"), "--balance", "9,0,0,0"],
         "9 is outside -8..8"),
    ]:  # fmt: skip
        code, _, err = export(*args)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and message in lines[0], err
    assert not any((tmp_path / n).exists() for n in ("x.mtn", "y.mtn", "z"))


# ---------------------------------------------------------------------- Cortex-M3 build
@pytest.mark.skipif(
    ARM_CC is None or shutil.which("make") is None,
    reason="arm-none-eabi-gcc (Debian package gcc-arm-none-eabi) or make is not installed",
)
def test_both_programs_build_for_the_cortex_m3_with_the_balance(tmp_path):
    def size(folder: Path, **sources: str) -> tuple[int, int]:
        build = subprocess.run(
            ["make", "-C", str(folder), *(f"{k}={v}" for k, v in sources.items()),
             "EXTRA_CFLAGS=-Werror -Wextra"], capture_output=True, text=True,
        )  # fmt: skip
        assert build.returncode == 0, build.stdout + build.stderr
        text, data, bss = re.findall(r"\n\s*(\d+)\s+(\d+)\s+(\d+)", build.stdout)[0]
        return int(text), int(data) + int(bss)

    plan = make_plan(load_gait("fast"), Calibration())
    sizes = {}
    for name, balance in (("off", None), ("on", ON)):
        folder = write_cm530_project(plan, tmp_path / f"gait_{name}", "fast", balance=balance)
        sizes["gait", name] = size(folder, DXL_SRC=str(HERE / "dxl_noop.c"))
        folder, _ = write_cm530_set_project(
            builtin_set(), Calibration(), tmp_path / f"steer_{name}", speed=None, step_ms=None,
            force=False, balance=balance,
        )  # fmt: skip
        sizes["steer", name] = size(
            folder, DXL_SRC=str(HERE / "dxl_noop.c"), ZGB_SRC=str(HERE / "zigbee_min.c")
        )
    for program in ("gait", "steer"):
        (text_off, ram_off), (text_on, ram_on) = sizes[program, "off"], sizes[program, "on"]
        print(f"{program}: text {text_off} -> {text_on} bytes, data+bss {ram_off} -> {ram_on}")
        assert 0 < text_on - text_off < 2048 and 0 < ram_on - ram_off <= 64
    symbols = subprocess.run(
        ["arm-none-eabi-nm", str(tmp_path / "gait_on" / "evogait_gait.elf")],
        capture_output=True, text=True,
    ).stdout  # fmt: skip
    assert {"balance_law", "balance_step", "gyro_read", "gyro_init"} <= {
        line.split()[-1] for line in symbols.splitlines()
    }
