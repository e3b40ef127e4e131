"""evogait record against an emulated AX-12 bus (real pseudo-terminal, first-order servos)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from ax12_emulator import AX12Bus, interrupt_after_syncs
from click.testing import CliRunner
from hw_helpers import LATENCY, PRESENT, check_every_command_was_safe

from evogait.cli import cli
from evogait.hardware.calibration import Calibration, save_calibration
from evogait.hardware.plan import make_plan
from evogait.hardware.recorder import decode_sample, signed
from evogait.hardware.recording import RecordingError, load_recording
from evogait.robot.bioloid_a.constants import GAIT_IDS, READY_POSE_TICKS

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
TAU_S = 0.03
JITTER_TICKS = 4  # the pty's and a busy machine's timing jitter, at the gait's speeds


def _record(*args: str):
    return CliRunner().invoke(cli, ["record", *args, *LATENCY])


def _expected(rec, col: int, servo_col: int, start: float) -> np.ndarray:
    """The emulator's first-order law at the recorded sample times of sampled column
    ``col`` (goal column ``servo_col``), from the recorded goal times; ``start`` = the
    position at the first goal."""
    goals, times = rec.goal_ticks[:, servo_col].astype(float), rec.goal_t_s
    at_goal = [start]
    for k in range(1, len(times)):
        decay = math.exp(-(times[k] - times[k - 1]) / TAU_S)
        at_goal.append(goals[k - 1] + (at_goal[-1] - goals[k - 1]) * decay)
    out = []
    for t in rec.sample_t_s[:, col]:
        k = int(np.searchsorted(times, t, side="right")) - 1
        out.append(goals[k] + (at_goal[k] - goals[k]) * math.exp(-(t - times[k]) / TAU_S))
    return np.asarray(out)


def test_decoding_of_speed_load_and_voltage():
    assert signed(0x0000) == 0 and signed(0x03FF) == 1023
    assert signed(0x0400 | 100) == -100 and signed(0x07FF) == -1023
    assert decode_sample([0x00, 0x02, 0x0A, 0x04, 0x20, 0x00, 118]) == (512, -10, 32, 11.8)


def test_record_a_gait(tmp_path, gait, gait_file):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        result = _record(str(gait_file), "--port", str(emu.path), "--out", str(out),
                         "--cycles", "2", "--mass", "1.7")  # fmt: skip
        torque, syncs = emu.torque(), emu.syncs()
    assert result.exit_code == 0, result.output
    check_every_command_was_safe(emu)
    rec = load_recording(out)
    assert rec.kind == "gait" and rec.mass_kg == 1.7
    assert rec.sampled_ids == tuple(GAIT_IDS)  # --sample moving: the legs
    sent = np.asarray([[s[i][0] for i in range(1, 19)] for s in syncs[1:]])  # after the ramp
    plan = make_plan(gait, Calibration())
    assert (rec.goal_ticks == sent).all() and (sent == np.vstack([plan.ticks] * 2)).all()
    assert rec.goal_t_s[0] == 0.0 and (np.diff(rec.goal_t_s) > 0).all()
    assert (np.diff(rec.sample_t_s.ravel()) > 0).all() and rec.sample_t_s.min() > 0
    assert rec.sample_t_s.shape[0] >= 20, rec.sample_t_s.shape  # a few full samples per row
    assert set(np.unique(rec.goal_slope)) == {32} and (rec.voltage_v == 12.0).all()
    errors = []
    for col, servo_id in enumerate(rec.sampled_ids):
        servo_col = servo_id - 1
        expected = _expected(rec, col, servo_col, float(plan.ticks[0, servo_col]))
        errors.append(np.abs(rec.position_ticks[:, col] - expected))
    errors = np.concatenate(errors)
    assert np.median(errors) <= 1.0 and errors.max() <= JITTER_TICKS, errors.max()
    assert np.abs(rec.speed).max() > 0 and np.abs(rec.load).max() > 0
    assert set(torque.values()) == {0}


def test_record_an_explicit_sample_list(tmp_path, gait_file):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        result = _record(str(gait_file), "--port", str(emu.path), "--out", str(out),
                         "--sample", "13")  # fmt: skip
    assert result.exit_code == 0, result.output
    rec = load_recording(out)
    assert rec.sampled_ids == (13,) and rec.sample_rate_hz > 100


def test_step_test(tmp_path):
    out = tmp_path / "step.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        result = _record("--test", "step", "--joint", "13", "--port", str(emu.path),
                         "--out", str(out), "--steps", "2", "--hold-ms", "100",
                         "--amplitude", "20")  # fmt: skip
        received, tables, torque = emu.received, emu.tables(), emu.torque()
    assert result.exit_code == 0, result.output
    check_every_command_was_safe(emu)
    slope_writes = [r for r in received if r.instruction == 0x03 and r.params[0] in (28, 29)]
    assert [(r.servo_id, list(r.params)) for r in slope_writes] == [
        (13, [28, s, s]) for s in (16, 32, 64, 32)
    ]
    assert tables[13][28:30] == bytes([32, 32]) and torque[13] == 0
    rec = load_recording(out)
    assert rec.kind == "step" and rec.sampled_ids == (13,)
    per_slope = 1 + 4 * 2
    assert rec.goal_slope.tolist() == [16] * per_slope + [32] * per_slope + [64] * per_slope
    ready = np.asarray(READY_POSE_TICKS)
    offsets = rec.goal_ticks - ready
    assert (np.delete(offsets, 12, axis=1) == 0).all()
    assert set(offsets[:, 12].tolist()) == {-20, 0, 20}
    # every slope write came before the goal row it belongs to: the servo was at rest
    assert rec.sample_rate_hz > 200  # one servo, position every read
    assert abs(int(rec.position_ticks.max()) - (ready[12] + 20)) <= 1


def test_step_test_refuses_bad_input_in_one_line(tmp_path):
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        port = str(emu.path)
        cases = {
            "--joint 99": ["--joint", "99"],
            "--amplitude 0": ["--joint", "13", "--amplitude", "0"],
            "--amplitude 51": ["--joint", "13", "--amplitude", "51"],
        }
        upper = list(Calibration().upper)
        upper[12] = READY_POSE_TICKS[12] + 5
        cal = save_calibration(Calibration(upper=tuple(upper)), tmp_path / "cal.json")
        cases["limits"] = ["--joint", "13", "--calibration", str(cal)]
        for what, extra in cases.items():
            result = _record("--test", "step", "--port", port, "--out",
                             str(tmp_path / "x.json"), *extra)  # fmt: skip
            assert result.exit_code == 2, (what, result.output)
            assert len(result.output.strip().splitlines()) == 1, (what, result.output)
        assert not emu.received  # nothing reached the bus
    assert not (tmp_path / "x.json").exists()


def test_record_bad_port_and_existing_output(tmp_path, gait_file):
    out = tmp_path / "rec.json"
    result = _record(str(gait_file), "--port", str(tmp_path / "ttyUSB9"), "--out", str(out))
    assert result.exit_code == 2 and "does not exist" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not out.exists()
    out.write_text("old")
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = _record(str(gait_file), "--port", str(emu.path), "--out", str(out))
        assert not emu.received
    assert result.exit_code == 2 and "exists" in result.output and out.read_text() == "old"
    assert len(result.output.strip().splitlines()) == 1
    for extra in (["--joint", "13"], []):  # a step-test flag with a gait; neither
        args = [str(gait_file)] if extra else []
        result = _record(*args, "--port", "x", "--out", str(tmp_path / "y.json"), *extra)
        assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1


def test_an_error_mid_recording_saves_the_partial_recording(tmp_path, gait_file):
    out = tmp_path / "rec.json"
    # servo 9 (sampled) reports overload from the 4th sync write on
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S, overload_after_syncs=(9, 4)) as emu:
        result = _record(str(gait_file), "--port", str(emu.path), "--out", str(out),
                         "--cycles", "3")  # fmt: skip
        torque = emu.torque()
    assert result.exit_code == 2, result.output
    last = result.output.strip().splitlines()[-1]
    assert "overload error during the recording" in last and "torque is off" in last
    assert "written to" in last
    assert set(torque.values()) == {0}
    rec = load_recording(out)
    assert 1 <= rec.goal_ticks.shape[0] < 30


def test_ctrl_c_mid_recording_switches_torque_off_and_saves(tmp_path, gait_file):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        returncode, stderr = interrupt_after_syncs(
            emu,
            [
                "record",
                str(gait_file),
                "--port",
                str(emu.path),
                "--out",
                str(out),
                "--cycles",
                "0",
                *LATENCY,
            ],
        )
        torque = emu.torque()
    assert returncode == 130, stderr
    assert "interrupted" in stderr and "torque is off on all servos" in stderr
    assert "written to" in stderr
    assert set(torque.values()) == {0}
    check_every_command_was_safe(emu)
    rec = load_recording(out)
    assert rec.goal_ticks.shape[0] >= 14 and rec.sample_t_s.shape[0] >= 1


def test_load_recording_of_a_truncated_or_corrupt_file(tmp_path, gait_file):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        assert _record(str(gait_file), "--port", str(emu.path), "--out", str(out)).exit_code == 0
    text = out.read_text()
    bad = {
        "truncated": text[: len(text) // 2],
        "empty": "",
        "binary": "\x00\xff garbage",
        "wrong shape": text.replace('"sampled_ids":[9,', '"sampled_ids":['),
    }
    for what, content in bad.items():
        path = tmp_path / f"{what}.json"
        path.write_text(content, encoding="latin-1")
        with pytest.raises(RecordingError) as info:
            load_recording(path)
        assert "\n" not in str(info.value), what
