"""Defence in depth: every path that produces servo commands refuses NaN, infinite and
out-of-limit goals and bad speeds on its own (plan, CM-530 table, .mtn writer, each
live sync write), before anything is written or sent; Ctrl-C during the preflight
sends no motion command; implausible calibration readings are warned about."""

from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from ax12_emulator import AX12Bus
from click.testing import CliRunner
from hw_helpers import small_gait

import evogait.gait
from evogait.cli import cli, main
from evogait.cm530.gait_program import write_cm530_project
from evogait.gait import MatrixGait, SinusoidGait
from evogait.live.bus import Bus
from evogait.live.play import play_gait
from evogait.motionfile.write import motion_export
from evogait.robot.bioloid_a.constants import ZERO_TICKS
from evogait.transfer.calibration import DEFAULT_SPEED_CAP, Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import GaitPlan, check_commands, make_plan

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
PRESENT = {i: 512 + (i % 5) * 20 - 40 for i in range(1, 19)}
LATENCY = ("--latency-ms", "100")
MOTION = (0x03, 0x83)  # WRITE (goal, torque) and SYNC WRITE


def poisoned(value: float, motor: int = 13, from_phase: float = 0.5) -> MatrixGait:
    """A gait built directly (no gait-file validation) whose ID ``motor`` evaluates to
    ``value`` from ``from_phase`` on: what a sinusoid of huge frequency does."""

    class Poisoned(MatrixGait):
        def _values(self, s: np.ndarray) -> np.ndarray:
            out = np.array(super()._values(s), dtype=float)
            out[self.motor_ids.index(motor), s >= from_phase] = value
            return out

    base = small_gait()
    return Poisoned(table=base.table, motor_ids=base.motor_ids, period_s=1.0)


def huge_frequency_sinusoid() -> SinusoidGait:
    # a sinusoid whose evaluation overflows: a sin(...) + d is inf or nan
    return SinusoidGait(a=[1e308], b=[1], c=[0.0], d=[1e308], motor_ids=(13,), period_s=1.0)


BAD_GAITS = {
    "nan": lambda: poisoned(float("nan")),
    "inf": lambda: poisoned(float("inf")),
    "-inf": lambda: poisoned(float("-inf")),
    "huge": lambda: poisoned(1e300),
    "outside": lambda: poisoned(5000.0),
}


def _bad_gait(kind: str):
    if kind == "sinusoid":
        try:
            gait = huge_frequency_sinusoid()
        except ValueError:
            pytest.skip("SinusoidGait now refuses a huge frequency itself")
        with np.errstate(all="ignore"):
            if np.isfinite(gait.joint_targets(np.linspace(0, 1, 64))).all():
                pytest.skip("this numpy evaluates the sinusoid to finite values")
        return gait
    return BAD_GAITS[kind]()


KINDS = [*BAD_GAITS, "sinusoid"]


@pytest.mark.parametrize("kind", KINDS)
def test_plan_and_mtn_writer_refuse_naming_servo_and_time(kind):
    gait = _bad_gait(kind)
    for clamp in (False, True):
        if kind in ("outside", "huge") and clamp:
            continue  # finite: --clamp clips it (tested below)
        for produce in (make_plan, motion_export):
            with pytest.raises(LimitError) as info:
                produce(gait, Calibration(), clamp=clamp)
            message = str(info.value)
            assert "servo 13 (r_knee)" in message and "\n" not in message
            if kind != "sinusoid":
                assert "t = 0.500 s" in message, message
    clipped = make_plan(poisoned(5000.0), Calibration(), clamp=True)
    assert clipped.ticks[:, 12].max() == 544 and clipped.num_clamped > 0


@pytest.fixture
def bad_gait_loader(monkeypatch):
    """The CLI's gait loader returns a gait that never went through a gait file."""

    def install(gait):
        monkeypatch.setattr(evogait.gait, "load_gait", lambda spec: gait)

    return install


@pytest.mark.parametrize("kind", KINDS)
def test_every_exporter_refuses_and_writes_nothing(tmp_path, capsys, bad_gait_loader, kind):
    bad_gait_loader(_bad_gait(kind))
    for fmt, out in (("mtn", tmp_path / "walk.mtn"), ("cm530-c", tmp_path / "fw")):
        code = main(["export", "whatever", "--format", fmt, "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1 and "servo 13 (r_knee)" in err
        assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no temp file either


@pytest.mark.parametrize("kind", KINDS)
def test_play_refuses_and_sends_nothing(tmp_path, capsys, bad_gait_loader, kind):
    bad_gait_loader(_bad_gait(kind))
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        code = main(["play", "whatever", "--port", str(emu.path), *LATENCY])
        received = emu.received
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "servo 13 (r_knee)" in err
    assert received == []


def _plan(**change) -> GaitPlan:
    plan = make_plan(small_gait(), Calibration())
    ticks = plan.ticks.astype(float)
    if "goal" in change:
        ticks[3, 4] = change.pop("goal")
    return dataclasses.replace(plan, ticks=ticks, **change)


BAD_PLANS = {
    "nan goal": ({"goal": float("nan")}, "servo 5 (r_elbow) has no valid target at t = 0.075 s"),
    "goal 5000": ({"goal": 5000.0}, "servo 5 (r_elbow) leaves its limits at t = 0.075 s"),
    "goal -1": ({"goal": -1.0}, "servo 5 (r_elbow) leaves its limits"),
    "fractional": ({"goal": 400.5}, "is not a whole number of ticks"),
    "speed 0": (
        {"speed": 0},
        "servo 1 (r_shoulder_pitch) moving speed 0 at t = 0.000 s (phase 0.000, step 0 of 10) "
        f"is outside 1..{DEFAULT_SPEED_CAP}",
    ),
    "speed cap + 1": ({"speed": DEFAULT_SPEED_CAP + 1}, f"moving speed {DEFAULT_SPEED_CAP + 1}"),
}


@pytest.mark.parametrize("name", BAD_PLANS)
def test_cm530_writer_and_player_refuse_a_hand_made_plan(tmp_path, name):
    """A plan that did not come from make_plan is checked again by each consumer."""
    change, needle = BAD_PLANS[name]
    plan = _plan(**change)
    with pytest.raises(LimitError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        write_cm530_project(plan, tmp_path / "fw")
    assert not (tmp_path / "fw").exists() and list(tmp_path.iterdir()) == []
    with AX12Bus(tmp_path, positions=PRESENT) as emu, Bus(str(emu.path), latency_ms=100) as bus:
        with pytest.raises(LimitError):
            play_gait(bus, plan)
        assert emu.received == []  # not even a ping


@pytest.mark.parametrize(
    ("goal", "speed", "needle"),
    [
        (float("nan"), 50, "servo 6 (l_elbow) has no valid target at t = 1.250 s"),
        (float("inf"), 50, "no valid target"),
        (2000, 50, "servo 6 (l_elbow) leaves its limits at t = 1.250 s: 2000 ticks"),
        (500, 0, "moving speed 0"),
        (500, float("nan"), "moving speed nan"),
        (500, 1024, f"outside 1..{DEFAULT_SPEED_CAP}"),
    ],
)
def test_sync_write_is_the_last_line_of_defence(tmp_path, goal, speed, needle):
    goals = np.full(18, 500.0)
    goals[[6, 7]] = 350, 650  # inside the hip-yaw limits
    goals[5] = goal
    speeds = np.full(18, 50.0)
    speeds[5] = speed
    with AX12Bus(tmp_path) as emu, Bus(str(emu.path), latency_ms=100) as bus:
        with pytest.raises(LimitError, match=needle.replace("(", r"\(").replace(")", r"\)")):
            bus.sync_write(goals, speeds, calibration=Calibration(), time_s=1.25)
        if speed != 1024:  # without a calibration the AX-12's own range applies
            with pytest.raises(LimitError):
                bus.sync_write(goals, speeds)
        goals[5], speeds[5] = 500, 50
        bus.sync_write(goals, speeds, calibration=Calibration())  # the same, made safe
        bus.read_word(1, 36)  # a round trip: the sync write has arrived
        syncs = emu.syncs()
    assert len(syncs) == 1 and syncs[0][6] == (500, 50)


def test_check_commands_returns_ints_and_counts_clipped_goals():
    goals = np.full((2, 18), 512.0)
    goals[:, [6, 7]] = 358, 666
    goals[1, 12] = 600  # ID 13 max 544
    ticks, clipped = check_commands(goals, 300, Calibration(), [0.0, 0.5], clamp=True)
    assert ticks.dtype.kind == "i" and ticks[1, 12] == 544 and clipped == 1
    assert ticks[0].tolist() == goals[0].astype(int).tolist()
    with pytest.raises(LimitError, match="pass `clamp`"):
        check_commands(goals, 300, Calibration(), [0.0, 0.5], clamp_hint=True)


def test_mtn_export_warns_about_the_servo_speed_like_cm530(tmp_path, capsys, bad_gait_loader):
    # 120 ticks in 0.1 s: about 529 speed units, above the default speed cap
    fast = MatrixGait(table=np.array([[400.0, 520.0]]), motor_ids=(13,), period_s=0.2)
    bad_gait_loader(fast)
    assert main(["export", "x", "--format", "mtn", "--out", str(tmp_path / "a.mtn")]) == 0
    mtn = capsys.readouterr().err.strip().splitlines()
    args = ["export", "x", "--format", "cm530-c", "--out", str(tmp_path / "fw"), "--step-ms", "100"]
    assert main(args) == 0
    c = capsys.readouterr().err.strip().splitlines()
    assert len(mtn) == 1 and len(c) == 1
    expected = "evogait: warning: servo 13 (r_knee) needs moving speed 529 to reach step"
    assert mtn[0].startswith(expected) and c[0].startswith(expected), (mtn, c)
    assert (
        f"speed cap is {DEFAULT_SPEED_CAP}" in mtn[0] and "it will lag behind the table" in mtn[0]
    )
    slow = MatrixGait(table=np.array([[500.0, 510.0]]), motor_ids=(13,), period_s=2.0)
    bad_gait_loader(slow)
    assert main(["export", "x", "--format", "mtn", "--out", str(tmp_path / "b.mtn")]) == 0
    assert capsys.readouterr().err == ""
    # --clamp is reported by the .mtn export too
    bad_gait_loader(MatrixGait(table=np.array([[500.0, 600.0]]), motor_ids=(13,), period_s=2.0))
    args = ["export", "x", "--format", "mtn", "--out", str(tmp_path / "c.mtn"), "--clamp"]
    assert main(args) == 0
    assert "--clamp clipped 1 target(s)" in capsys.readouterr().err


@pytest.mark.parametrize(("instruction", "count"), [(0x01, 1), (0x02, 36)])
def test_ctrl_c_during_preflight_sends_no_motion_command(tmp_path, gait_file, instruction, count):
    """SIGINT at the first ping, or at the last read of the preflight (36 = 18 angle-limit
    reads + 18 present positions): the player stops before the ramp's first sync write."""
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        process = subprocess.Popen(
            [sys.executable, "-m", "evogait.cli", "play", str(gait_file),
             "--port", str(emu.path), "--cycles", "0", *LATENCY],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        emu.arm_signal(process.pid, signal.SIGINT, instruction, count)
        _, stderr = process.communicate(timeout=30)
        time.sleep(0.05)
        received = emu.received
        torque = emu.torque()
    assert process.returncode == 130, stderr
    (line,) = stderr.strip().splitlines()
    assert "interrupted before the first motion command" in line
    assert "torque is off on all servos" in line
    assert sum(1 for r in received if r.instruction == instruction) >= count  # it did fire
    assert not [r for r in received if r.instruction == 0x83]  # no sync write
    writes = [r for r in received if r.instruction == 0x03]
    assert writes and all(r.params == bytes([24, 0]) for r in writes)  # torque off only
    assert set(torque.values()) == {0}


def test_pose_save_calibration_warns_on_implausible_readings(tmp_path):
    runner = CliRunner()
    # the reference pose of a robot whose horns sit a few ticks off
    reference = {i: int(ZERO_TICKS[i - 1]) + (i % 7) - 3 for i in range(1, 19)}
    cases = {
        "ends": ({i: 0 if i % 2 else 1023 for i in range(1, 19)}, ["every servo reads 0 or 1023"]),
        "some": (
            {**reference, 4: 0, 9: 1023},
            ["servo(s) 4, 9 read 0 or 1023", "offset(s) of servo(s) 4 (-512), 9 (+511) ticks"],
        ),
        "far": ({**reference, 13: 700}, ["offset(s) of servo(s) 13 (+188) ticks"]),
        "fine": (reference, []),
    }
    for name, (positions, needles) in cases.items():
        out = tmp_path / f"{name}.json"
        with AX12Bus(tmp_path, positions=positions) as emu:
            result = runner.invoke(
                cli,
                ["pose", "--port", str(emu.path), "--save-calibration", str(out), *LATENCY],
            )
        assert result.exit_code == 0, result.output
        warnings = [line for line in result.stderr.splitlines() if "warning" in line]
        assert len(warnings) == len(needles), (name, warnings)
        for warning, needle in zip(warnings, needles, strict=True):
            assert warning.startswith("evogait: warning: ") and needle in warning, warning
        assert json.loads(out.read_text())["servos"]["13"]["offset"] == positions[13]


def test_hardware_error_is_the_class_of_every_refusal():
    assert issubclass(LimitError, HardwareError) and LimitError.exit_code == 2


def test_the_command_line_names_its_flag_where_the_library_names_the_parameter(
    tmp_path, capsys, bad_gait_loader
):
    """Library: 'pass `clamp`'; evogait export: 'pass --clamp' (cli maps parameters to flags)."""
    from evogait.cli import main

    bad_gait_loader(BAD_GAITS["outside"]())
    code = main(["export", "x", "--format", "mtn", "--out", str(tmp_path / "o.mtn")])
    err = capsys.readouterr().err
    assert code == 2 and "pass --clamp" in err and "`" not in err
