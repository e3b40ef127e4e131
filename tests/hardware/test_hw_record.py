"""evogait record against an emulated AX-12 bus (real pseudo-terminal, first-order servos)."""

from __future__ import annotations

import math
import re
import sys

import numpy as np
import pytest
from ax12_emulator import AX12Bus, interrupt_after_syncs
from click.testing import CliRunner
from hw_helpers import PRESENT, check_every_command_was_safe, small_gait

from evogait.cli import cli, main
from evogait.live.bus import Bus
from evogait.live.recorder import Recorder, decode_sample, signed
from evogait.live.recorder import record as record_plan
from evogait.recording import RecordingError, load_recording
from evogait.robot.bioloid_a.constants import GAIT_IDS, READY_POSE_TICKS
from evogait.transfer.calibration import Calibration, save_calibration
from evogait.transfer.playback import make_plan

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")

LATENCY = ("--latency-ms", "255")
"""The longest latency timer: 512 ms for a status packet, so a reading survives a busy
CI machine not scheduling the emulated bus for a second (two tries); a failed full-suite
run here saw 'servo 14 stopped answering' at 100 ms."""
TAU_S = 0.03
# How many samples fit between rows depends on the machine's speed and load (see
# tests/hardware/sample_rate.py for the figures); these tests check what holds under any
# load: every sample is exactly a reading the bus answered, at a time that brackets it,
# and every reading follows the emulated servo's law at the bus' own clock.


ROOMY = ("--step-ms", "100")
"""Rows 100 ms apart for the gait recordings: room for a full sample (10 reads) between
two rows even where a loaded machine makes one read take 10 ms."""


@pytest.fixture
def gait():
    """The small gait at 1 s a cycle: 10 rows of 100 ms (ROOMY)."""
    return small_gait(period_s=1.0)


def _record(*args: str):
    roomy = () if "--test" in args else ROOMY
    return CliRunner().invoke(cli, ["record", *args, *LATENCY, *roomy])


def _check_samples_are_bus_answers(rec, received, answers, tau_s: float = TAU_S) -> int:
    """Every sample of ``rec`` is exactly a READ of 36..42 the emulated bus answered, in
    round-robin order, stamped after its answer and before the next request; the answers
    follow the first-order law from the goals' arrival times (the bus' clock). Returns the
    number of readings checked."""
    syncs = [r for r in received if r.instruction == 0x83]
    row0 = syncs[1].time  # the ramp is syncs[0]; the gait's first row
    kept = [a for a in answers if a[2] == 36 and len(a[3]) == 7 and a[0] > row0]
    num, width = rec.sample_t_s.shape
    assert width == len(rec.sampled_ids)
    assert num * width <= len(kept) < (num + 1) * width, (num, width, len(kept))
    # the very readings, decoded: position, speed, load, voltage
    for i in range(num):
        for j, servo_id in enumerate(rec.sampled_ids):
            t, answered_id, _, data = kept[i * width + j]
            assert answered_id == servo_id, (i, j)
            got = (rec.position_ticks[i, j], rec.speed[i, j], rec.load[i, j], rec.voltage_v[i, j])
            assert got == decode_sample(data), (i, j)
    # times: some t0 puts every sample after its answer and before the next request, and
    # every goal row before the bus got the next one
    stamps = rec.sample_t_s.ravel()
    answered = np.asarray([a[0] for a in kept])
    low = float(np.max(answered[: len(stamps)] - stamps))
    high = float(np.min(answered[1 : len(stamps) + 1] - stamps[: len(answered) - 1]))
    arrivals = np.asarray([r.time for r in syncs[2 : 1 + len(rec.goal_t_s)]])
    high = min(high, float(np.min(arrivals - rec.goal_t_s[: len(arrivals)])))
    assert low <= high + 1e-6, (low, high)
    # the law, from the goal arrivals (the times the emulator applied them)
    sync_t = np.asarray([r.time for r in syncs[1:]])
    goals = rec.goal_ticks.astype(float)
    at_goal = [np.asarray(rec.goal_ticks[0], float)]  # settled there by the ramp
    for k in range(1, len(sync_t)):
        decay = math.exp(-(sync_t[k] - sync_t[k - 1]) / tau_s)
        at_goal.append(goals[k - 1] + (at_goal[-1] - goals[k - 1]) * decay)
    for t, servo_id, _, data in kept:
        k = int(np.searchsorted(sync_t, t, side="right")) - 1
        col = servo_id - 1
        law = goals[k, col] + (at_goal[k][col] - goals[k, col]) * math.exp(-(t - sync_t[k]) / tau_s)
        assert abs(decode_sample(data)[0] - law) <= 0.5 + 1e-6, (t, servo_id, law)
    return len(kept)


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
        received, answers = emu.received, emu.answers
    assert result.exit_code == 0, result.output
    check_every_command_was_safe(emu)
    rec = load_recording(out)
    assert rec.kind == "gait" and rec.mass_kg == 1.7
    assert rec.sampled_ids == tuple(GAIT_IDS)  # --sample moving: the legs
    sent = np.asarray([[s[i][0] for i in range(1, 19)] for s in syncs[1:]])  # after the ramp
    plan = make_plan(gait, Calibration(), step_ms=float(ROOMY[1]))
    assert (rec.goal_ticks == sent).all() and (sent == np.vstack([plan.ticks] * 2)).all()
    assert rec.goal_t_s[0] == 0.0 and (np.diff(rec.goal_t_s) > 0).all()
    assert (np.diff(rec.sample_t_s.ravel()) > 0).all() and rec.sample_t_s.min() > 0
    assert set(np.unique(rec.goal_slope)) == {32} and (rec.voltage_v == 12.0).all()
    assert _check_samples_are_bus_answers(rec, received, answers) >= rec.sample_t_s.size >= 10
    assert np.abs(rec.speed).max() > 0 and np.abs(rec.load).max() > 0
    assert set(torque.values()) == {0}


def test_record_an_explicit_sample_list(tmp_path, gait_file):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        result = _record(str(gait_file), "--port", str(emu.path), "--out", str(out),
                         "--sample", "13")  # fmt: skip
        received, answers = emu.received, emu.answers
    assert result.exit_code == 0, result.output
    rec = load_recording(out)
    assert rec.sampled_ids == (13,) and rec.sample_t_s.shape == (rec.sample_t_s.shape[0], 1)
    assert _check_samples_are_bus_answers(rec, received, answers) == rec.sample_t_s.size >= 1


def test_step_test(tmp_path):
    out = tmp_path / "step.json"
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        result = _record("--test", "step", "--joint", "13", "--port", str(emu.path),
                         "--out", str(out), "--steps", "2", "--hold-ms", "100",
                         "--amplitude", "20")  # fmt: skip
        received, tables, torque = emu.received, emu.tables(), emu.torque()
        answers = emu.answers
    assert result.exit_code == 0, result.output
    check_every_command_was_safe(emu)
    slope_writes = [r for r in received if r.instruction == 0x03 and r.params[0] in (28, 29)]
    assert [(r.servo_id, list(r.params)) for r in slope_writes] == [
        (13, [28, s, s]) for s in (16, 32, 64, 32)
    ]
    assert tables[13][28:30] == bytes([32, 32]) and torque[13] == 0
    rec = load_recording(out)
    assert rec.kind == "step" and rec.sampled_ids == (13,)
    # each row is recorded with the slope in effect on the bus when it arrived (a slope
    # write is made only where it fits before its row; on a loaded machine it may come
    # a row later)
    syncs = [r for r in received if r.instruction == 0x83][1:]  # after the ramp
    in_effect = []
    for sync in syncs:
        before = [w.params[1] for w in slope_writes if w.time < sync.time]
        in_effect.append(before[-1] if before else 32)
    assert rec.goal_slope.tolist() == in_effect
    assert sorted(set(in_effect)) == [16, 32, 64] and in_effect[0] == 16
    per_slope = 1 + 4 * 2
    assert rec.goal_ticks.shape[0] == 3 * per_slope
    ready = np.asarray(READY_POSE_TICKS)
    offsets = rec.goal_ticks - ready
    assert (np.delete(offsets, 12, axis=1) == 0).all()
    assert offsets[:per_slope, 12].tolist() == [0, 20, 0, -20, 0, 20, 0, -20, 0]
    assert (offsets[:, 12].reshape(3, per_slope) == offsets[:per_slope, 12]).all()
    assert _check_samples_are_bus_answers(rec, received, answers) >= rec.sample_t_s.size >= 1


def test_step_test_refuses_bad_input_in_one_line(tmp_path, capsys):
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
            code = main(["record", "--test", "step", "--port", port, "--out",
                         str(tmp_path / "x.json"), *extra, *LATENCY])  # fmt: skip
            err = capsys.readouterr().err
            assert code == 2, (what, err)
            (line,) = err.strip().splitlines()
            assert line.startswith("evogait: error: "), (what, line)
        assert emu.bytes_in == 0  # nothing reached the bus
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
    # Whichever read sees the alarm first names it: a sample or the health check.
    assert re.search(r"servo 9 .*overload error during (the recording|cycle \d+)", last), last
    assert "torque is off" in last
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
                *ROOMY,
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


def test_a_recording_with_no_full_sample_says_so_and_claims_no_file(tmp_path, gait_file):
    # 1 ms rows leave no room for 18 reads: the gait plays, nothing can be sampled. The
    # command used to end with "wrote OUT" and status 0 though no file existed.
    out = tmp_path / "rec.json"
    every = ",".join(map(str, range(1, 19)))
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S) as emu:
        result = CliRunner().invoke(
            cli, ["record", str(gait_file), "--port", str(emu.path), "--out", str(out),
                  *LATENCY, "--step-ms", "1", "--sample", every],
        )  # fmt: skip
        torque = emu.torque()
    assert result.exit_code == 2, result.output
    assert "no recording written" in result.output and "wrote" not in result.output
    assert not out.exists() and set(torque.values()) == {0}
    check_every_command_was_safe(emu)


def test_a_slow_first_estimate_of_a_read_expires(tmp_path, gait):
    # The recorder reads only when its estimate of a read (from the last 32) fits before
    # the next row. Learnt from a few slow reads (a busy moment), the estimate used to
    # keep every later read from fitting, and so from ever being corrected: nothing more
    # was recorded. Each gap without a read now forgets the oldest timing.
    plan = make_plan(gait, Calibration(), step_ms=float(ROOMY[1]))  # 10 rows a cycle
    emu = AX12Bus(tmp_path, positions=PRESENT, tau_s=TAU_S)
    with emu, Bus(str(emu.path), 1_000_000, float(LATENCY[1]), plan.robot) as bus:
        recorder = Recorder(bus, (13,), None, None)
        recorder._durations.extend([0.5] * 32)  # as if the first reads took 0.5 s
        record_plan(bus, plan, recorder, lambda r: "", cycles=6)
    assert len(recorder.goal_t) == 60
    assert len(recorder.rows) >= 1  # the estimate expired within the 60 rows
    assert max(recorder._durations) < 0.5
