"""The default speed cap, 400 AX-12 moving-speed units, on every path that moves or exports
motion (fact sheet section 12: the stock Type A loops ask up to 342-345 units, the AX-12's
no-load speed is about 490 units at 11.1 V and 440 at 9.9 V).

With the default calibration each path refuses a speed of 401 and takes 400, or, where it
derives the speed from the gait (the .mtn files, a CM-530 table's rows), warns that a
gait needing 401 units will lag and says nothing of one needing 400; with a calibration
file whose ``speed_cap`` is 450 each takes 401. The stock forward and backward loop pages
play through ``play`` on the emulated bus as RoboPlus plays them: no lag warning, every
goal the stock page's, at the stock pace. Every number here is the default's: this file
fails with any other ``DEFAULT_SPEED_CAP``.
"""

from __future__ import annotations

import inspect
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from ax12_emulator import AX12Bus
from click.testing import CliRunner
from hw_helpers import LATENCY, PRESENT, check_every_command_was_safe, small_gait

from evogait.cli import cli, main
from evogait.cm530.steer_program import steer_tables
from evogait.evolve.config import parse_config
from evogait.evolve.problem import ROUNDING, run_timebase
from evogait.evolve.search_config import PeriodConfig
from evogait.gait import MatrixGait, load_gait_file, save_gait
from evogait.live.bus import Bus
from evogait.live.steering import drive_robot, drive_tables, parse_keys
from evogait.motionfile.format import slot_ids
from evogait.motionfile.read import read_motion
from evogait.motionfile.write import motion_export
from evogait.robot.bioloid_a.constants import GAIT_IDS, READY_POSE_TICKS
from evogait.steer import STOCK_BLOCKS, builtin_set, load_set, speed_cap_rad_s
from evogait.steer.drive import DriveConfig
from evogait.steer.effects import measure_effects
from evogait.steer.plan import DrivePlan, compile_plan, load_plan
from evogait.transfer.calibration import (
    DEFAULT_SPEED_CAP,
    TICKS_PER_S_PER_SPEED_UNIT,
    Calibration,
    load_calibration,
    save_calibration,
)
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import check_commands, make_plan

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
STOCK = Path(__file__).resolve().parents[1] / "data" / "stock_typea" / "typea_blocks.mtn"
REFUSED = "exceeds the speed cap 400 (defaults)"
RPM_PER_UNIT = 0.111


@pytest.fixture
def cap450(tmp_path) -> Path:
    """A calibration file that raises the speed cap to 450 (all else the defaults)."""
    return save_calibration(Calibration(speed_cap=450), tmp_path / "cap450.json")


def needing(units: int) -> MatrixGait:
    """Servo 13 (r_knee) between two keyframes 440 ms apart, a move that needs exactly
    ``units`` (400 or 401) moving-speed units: 399 or 400 ticks in 0.44 s."""
    ticks = {400: 399.0, 401: 400.0}[units]
    assert math.ceil(ticks / 0.44 / TICKS_PER_S_PER_SPEED_UNIT) == units
    return MatrixGait(table=np.array([[100.0, 100.0 + ticks]]), motor_ids=(13,), period_s=0.88)


def _one_line(text: str) -> str:
    (line,) = text.strip().splitlines()
    return line


# ------------------------------------------------------------------ the default itself
def test_the_default_is_400_units_above_the_stock_demand_below_the_no_load_speed(tmp_path):
    assert DEFAULT_SPEED_CAP == 400
    assert Calibration().speed_cap == load_calibration(None).speed_cap == 400
    bare = tmp_path / "bare.json"  # a calibration file that leaves speed_cap out
    bare.write_text(json.dumps({"format": "evogait-calibration"}))
    assert load_calibration(bare).speed_cap == 400
    # 400 units x 0.111 rpm = 44.4 rpm = 4.65 rad/s
    assert speed_cap_rad_s(400) == pytest.approx(44.4 * 2 * math.pi / 60, rel=1e-12)
    assert speed_cap_rad_s(400) == pytest.approx(4.65, abs=0.005)
    # no-load 59 rpm at 12 V, scaled to the supply: ~490 units at 11.1 V, ~440 at 9.9 V
    no_load = {volts: 59.0 * volts / 12.0 / RPM_PER_UNIT for volts in (11.1, 9.9)}
    assert no_load[11.1] == pytest.approx(492, abs=1) and no_load[9.9] == pytest.approx(439, abs=1)
    assert 345 < DEFAULT_SPEED_CAP < no_load[9.9] < no_load[11.1]


def test_the_search_period_speed_cap_defaults_to_400_and_a_config_keeps_its_own():
    assert PeriodConfig().speed_cap == 400
    cfg = parse_config({"search": {"period": {"evolve": True}}})
    assert cfg.search.period.speed_cap == 400
    # 23/24 of it (a row may wait 1 ms less than its step), less one tick per step.
    assert run_timebase(cfg).speed_rad_s == pytest.approx(speed_cap_rad_s(400) * 23 / 24 - ROUNDING)
    pinned = parse_config({"search": {"period": {"evolve": True, "speed_cap": 300}}})
    assert pinned.search.period.speed_cap == 300  # experiments/*.toml of the built-ins


# ------------------------------------------------------------------ make_plan, check_commands
def test_make_plan_refuses_401_takes_400_and_401_under_a_450_calibration(cap450):
    gait = small_gait()
    with pytest.raises(HardwareError, match=rf"`speed` 401 {re.escape(REFUSED)}"):
        make_plan(gait, Calibration(), speed=401)
    assert make_plan(gait, Calibration()).speed == 400  # no speed: the cap
    assert make_plan(gait, Calibration(), speed=400).speed == 400
    assert make_plan(gait, load_calibration(cap450), speed=401).speed == 401
    goals = make_plan(gait, Calibration()).ticks[:1]
    with pytest.raises(LimitError, match=r"moving speed 401 .* is outside 1\.\.400"):
        check_commands(goals, 401, Calibration(), [0.0])
    check_commands(goals, 400, Calibration(), [0.0])
    check_commands(goals, 401, load_calibration(cap450), [0.0])


# ------------------------------------------------------------------ play and record
CASES = {
    "401 refused": (False, ["--speed", "401"], None),
    "400": (False, ["--speed", "400"], 400),
    "no --speed: 400": (False, [], 400),
    "401 under 450": (True, ["--speed", "401"], 401),
}


@pytest.mark.parametrize("case", CASES)
def test_play_on_the_emulated_bus(tmp_path, gait_file, cap450, case):
    wide, extra, speed = CASES[case]
    cal_args = ["--calibration", str(cap450)] if wide else []
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = CliRunner().invoke(
            cli, ["play", str(gait_file), "--port", str(emu.path), *LATENCY, *extra, *cal_args]
        )
        received, syncs = emu.received, emu.syncs()
    if speed is None:
        assert result.exit_code == 2 and REFUSED in _one_line(result.output), result.output
        assert received == []  # not even a ping
        return
    assert result.exit_code == 0, result.output
    assert "lag" not in result.output
    assert syncs[1:] and all(s == speed for row in syncs[1:] for _, s in row.values())
    check_every_command_was_safe(emu, load_calibration(cap450) if wide else None)


@pytest.mark.parametrize("case", CASES)
def test_record_on_the_emulated_bus(tmp_path, cap450, case):
    wide, extra, speed = CASES[case]
    gait = save_gait(small_gait(period_s=1.0), tmp_path / "slow.json")  # rows 100 ms apart
    out = tmp_path / "rec.json"
    cal_args = ["--calibration", str(cap450)] if wide else []
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=0.03) as emu:
        result = CliRunner().invoke(
            cli,
            ["record", str(gait), "--port", str(emu.path), "--out", str(out),
             "--latency-ms", "255", "--step-ms", "100", *extra, *cal_args],
        )  # fmt: skip
        received, syncs = emu.received, emu.syncs()
    if speed is None:
        assert result.exit_code == 2 and REFUSED in _one_line(result.output), result.output
        assert received == [] and not out.exists()
        return
    assert result.exit_code == 0, result.output
    assert all(s == speed for row in syncs[1:] for _, s in row.values())
    assert json.loads(out.read_text())["settings"]["speed"] == speed


# ------------------------------------------------------------------ drive (live steering)
def test_drive_refuses_401_before_any_packet_and_its_tables_take_400_or_401_under_450(cap450):
    gaits = builtin_set()
    assert drive_tables(gaits, Calibration()).speed == 400  # no speed: the cap
    assert drive_tables(gaits, Calibration(), speed=400).speed == 400
    assert drive_tables(gaits, load_calibration(cap450), speed=401).speed == 401
    with pytest.raises(HardwareError, match=re.escape(f"`speed` 401 {REFUSED}")):
        drive_tables(gaits, Calibration(), speed=401)


def test_drive_robot_sends_nothing_at_401(tmp_path):
    with AX12Bus(tmp_path, positions=PRESENT) as emu, Bus(str(emu.path), latency_ms=100) as bus:
        with pytest.raises(HardwareError, match=re.escape(f"`speed` 401 {REFUSED}")):
            drive_robot(bus, builtin_set(), Calibration(), parse_keys("up"), speed=401)
        assert emu.received == []


@pytest.mark.parametrize("wide", [False, True], ids=["default", "450"])
def test_evogait_drive_port_drives_at_the_calibrations_cap(tmp_path, cap450, wide):
    cal_args = ["--calibration", str(cap450)] if wide else []
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = CliRunner().invoke(
            cli, ["drive", "--port", str(emu.path), *LATENCY, "--keys", "up,none", *cal_args]
        )
        syncs = emu.syncs()
    assert result.exit_code == 0, result.output
    speed = 450 if wide else 400
    assert len(syncs) > 10 and all(s == speed for row in syncs[1:] for _, s in row.values())
    assert f"at moving speed {speed}" in result.output
    check_every_command_was_safe(emu, load_calibration(cap450) if wide else None)


# ------------------------------------------------------------------ .mtn, .mtn set, CM-530
@pytest.mark.parametrize(
    ("units", "wide", "warns"), [(401, False, True), (400, False, False), (401, True, False)]
)
def test_mtn_export_warns_of_a_gait_needing_401(tmp_path, capsys, cap450, units, wide, warns):
    gait = save_gait(needing(units), tmp_path / "g.json")
    cal = load_calibration(cap450) if wide else Calibration()
    warning = motion_export(needing(units), cal).speed_warning
    cal_args = ["--calibration", str(cap450)] if wide else []
    code = main(["export", str(gait), "--format", "mtn", "--out", str(tmp_path / "g.mtn"),
                 *cal_args])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    if not warns:
        assert err == "" and warning is None
        return
    expected = (
        "servo 13 (r_knee) needs moving speed 401 to reach step 0 in time but the speed cap "
        "is 400 (defaults): it will lag behind the table"
    )
    assert warning == expected and _one_line(err) == f"evogait: warning: {expected}"


def square_wave(rate: float) -> MatrixGait:
    """A loop of 28 keyframes (as the stock loop) whose r_knee jumps 40 ticks twice a
    cycle, the legs otherwise in the ready pose; at speed rate ``rate`` (a keyframe
    0.080 / rate s) the jump needs 40 x rate / 0.080 / 2.271 units: 401 at rate 1.82, 400
    at 1.816."""
    ready = np.asarray(READY_POSE_TICKS, dtype=float)[np.asarray(GAIT_IDS) - 1]
    table = np.tile(ready[:, None], (1, 28))
    table[GAIT_IDS.index(13), :14] -= 20.0
    table[GAIT_IDS.index(13), 14:] += 20.0
    return MatrixGait(table=table, motor_ids=GAIT_IDS, period_s=28 * 0.080 / rate)


@pytest.mark.parametrize(
    ("units", "wide", "warns"), [(401, False, True), (400, False, False), (401, True, False)]
)
def test_mtn_set_export_warns_of_a_loop_needing_401(tmp_path, capsys, cap450, units, wide, warns):
    rate = {401: 1.82, 400: 1.816}[units]
    assert math.ceil(40 * rate / 0.080 / TICKS_PER_S_PER_SPEED_UNIT) == units
    save_gait(square_wave(rate), tmp_path / "forward.json")
    (tmp_path / "set.toml").write_text('[gaits]\nforward = "forward.json"\n')
    cal_args = ["--calibration", str(cap450)] if wide else []
    out = tmp_path / "new.mtn"
    code = main(["export", "--format", "mtn-set", "--base", str(STOCK),
                 "--set", str(tmp_path / "set.toml"), "--out", str(out), *cal_args])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    if not warns:
        assert err == ""
        return
    line = _one_line(err)
    assert line.startswith("evogait: warning: page 36: servo 13 (r_knee) needs moving speed 401")
    assert "but the speed cap is 400 (defaults): it will lag behind the table" in line


def test_mtn_set_of_the_stock_loops_says_nothing_at_the_default(tmp_path, capsys):
    """Their keyframes ask up to 342 units (a cap of 341 warns: test_hw_mtn_set)."""
    code = main(["export", "--format", "mtn-set", "--base", str(STOCK), "--set",
                 f"stock:{STOCK}", "--out", str(tmp_path / "stock.mtn")])  # fmt: skip
    assert code == 0 and capsys.readouterr().err == ""


def _gait_table_defines(folder: Path) -> dict[str, int]:
    header = (folder / "gait_table.h").read_text()
    return {
        k: int(header.split(f"#define {k} ")[1].split()[0])
        for k in ("GAIT_SPEED", "GAIT_SPEED_CAP")
    }


@pytest.mark.parametrize("case", CASES)
def test_cm530_gait_export_takes_the_speed_the_cap_allows(tmp_path, capsys, cap450, case):
    wide, extra, speed = CASES[case]
    out = tmp_path / "fw"
    cal_args = ["--calibration", str(cap450)] if wide else []
    code = main(["export", "fast", "--format", "cm530-c", "--out", str(out), *extra, *cal_args])
    err = capsys.readouterr().err
    if speed is None:
        assert code == 2 and REFUSED in _one_line(err), err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["cap450.json"]  # nothing written
        return
    assert code == 0 and err == "", err
    assert _gait_table_defines(out) == {"GAIT_SPEED": speed, "GAIT_SPEED_CAP": 450 if wide else 400}


@pytest.mark.parametrize(
    ("units", "wide", "warns"), [(401, False, True), (400, False, False), (401, True, False)]
)
def test_cm530_gait_export_warns_of_a_table_needing_401(
    tmp_path, capsys, cap450, units, wide, warns
):
    gait = save_gait(needing(units), tmp_path / "g.json")
    cal_args = ["--calibration", str(cap450)] if wide else []
    code = main(["export", str(gait), "--format", "cm530-c", "--out", str(tmp_path / "fw"),
                 "--step-ms", "440", *cal_args])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    if not warns:
        assert err == ""
        return
    assert _one_line(err) == (
        "evogait: warning: servo 13 (r_knee) needs moving speed 401 to reach step 0 in time "
        "but the gait runs at 400: it will lag behind the table"
    )


@pytest.mark.parametrize("case", CASES)
def test_cm530_set_export_takes_the_speed_the_cap_allows(tmp_path, capsys, cap450, case):
    wide, extra, speed = CASES[case]
    out = tmp_path / "fw"
    cal_args = ["--calibration", str(cap450)] if wide else []
    code = main(["export", "--format", "cm530-c", "--set", "builtin", "--out", str(out),
                 *extra, *cal_args])  # fmt: skip
    err = capsys.readouterr().err
    if speed is None:
        assert code == 2 and REFUSED in _one_line(err), err
        assert not out.exists()
        return
    assert code == 0 and err == "", err
    assert f"#define STEER_SPEED {speed}\n" in (out / "steer_table.h").read_text()


def test_cm530_steer_tables_default_to_400_and_the_stock_loops_keep_up(cap450):
    gaits = builtin_set()
    assert steer_tables(gaits, Calibration()).speed == 400
    assert steer_tables(gaits, load_calibration(cap450), speed=401).speed == 401
    with pytest.raises(HardwareError, match=re.escape(f"`speed` 401 {REFUSED}")):
        steer_tables(gaits, Calibration(), speed=401)
    # the stock loops at 24 ms rows ask up to 345 units (a cap of 344 lags: test_hw_cm530_set)
    assert steer_tables(load_set(f"stock:{STOCK}"), Calibration()).shortfall() is None


# ------------------------------------------------------------------ steering timelines
def test_drive_plans_timelines_and_effects_default_to_400(tmp_path):
    plain = tmp_path / "plan.toml"
    plain.write_text('[[steps]]\ngait = "forward"\ncycles = 2\n')
    assert load_plan(plain).speed_cap == 400 and DrivePlan(steps=()).speed_cap == 400
    tl = compile_plan(load_plan(plain))
    assert tl.speed_rad_s == speed_cap_rad_s(400)
    assert 0 < tl.peak_speed_rad_s() <= speed_cap_rad_s(400) + 1e-9
    raised = tmp_path / "raised.toml"
    raised.write_text('speed_cap = 401\n[[steps]]\ngait = "forward"\ncycles = 2\n')
    assert compile_plan(load_plan(raised)).speed_rad_s == speed_cap_rad_s(401)
    assert DriveConfig(goal_xy=(1.0, 0.0)).speed_cap == 400
    assert inspect.signature(measure_effects).parameters["speed_cap"].default == 400


# ------------------------------------------------------------------ the stock loops on the bus
@pytest.mark.parametrize("role", ["forward", "backward"])
def test_the_stock_loop_pages_play_as_roboplus_plays_them(tmp_path, capsys, role):
    """`import FILE.mtn --pages A-B`, then `play` at the loop's keyframe step (0.080 s /
    speed rate 2.7) with the default calibration: no lag warning, the goals the stock
    pages' own, at the moving speed of the cap, two cycles in two periods."""
    first, last = STOCK_BLOCKS[role].loop  # forward 36-39, backward 48-51, as in the stock file
    gait_path = tmp_path / f"{role}.json"
    assert main(["import", str(STOCK), "--pages", f"{first}-{last}", "--out", str(gait_path)]) == 0
    capsys.readouterr()
    gait = load_gait_file(gait_path)
    pages = read_motion(STOCK).pages[first - 1 : last]
    slots = slot_ids(Calibration().spec)
    stock = np.vstack([np.asarray(page.poses)[:, slots] for page in pages]).astype(int)
    assert stock.shape == (28, 18) and gait.num_timestamps == 28
    assert all(page.speed_rate == 2.7 and np.all(page.times_s == 0.08) for page in pages)
    step_s = gait.period_s / 28
    assert step_s == pytest.approx(0.08 / 2.7, rel=1e-9)
    start = {i: int(stock[0, i - 1]) for i in range(1, 19)}  # no long ramp to the first pose
    with AX12Bus(tmp_path, positions=start) as emu:
        result = CliRunner().invoke(
            cli,
            ["play", str(gait_path), "--port", str(emu.path), *LATENCY, "--cycles", "2",
             "--step-ms", f"{step_s * 1000:.9f}"],
        )  # fmt: skip
        syncs = emu.syncs()
        times = np.asarray([r.time for r in emu.received if r.instruction == 0x83])
    assert result.exit_code == 0, result.output
    assert "lag" not in result.output and "warning" not in result.output, result.output
    goals = np.asarray([[s[i][0] for i in range(1, 19)] for s in syncs[1:]])
    speeds = np.asarray([[s[i][1] for i in range(1, 19)] for s in syncs[1:]])
    assert (goals == np.vstack([stock, stock])).all()  # unchanged
    assert (speeds == 400).all()
    span = times[-1] - times[1]  # first to last gait row: 55 keyframe steps
    assert 55 * step_s - 0.05 < span < 55 * step_s + 0.5, span  # not slowed
    check_every_command_was_safe(emu)
