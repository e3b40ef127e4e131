"""evogait calibrate against an emulated AX-12 bus (real pseudo-terminal, real bytes).

One scenario, run once for the module (about 17 s: the servo test plays in real time,
5.7 s a joint): ``calibrate --joints 11,13`` is stopped by SIGINT during joint 2,
then the same command is run again and goes on from joint 2. Servo 11 answers its goals
after 5 ms, servo 13 after 40 ms with a dead band of 2 ticks. The tests below check
that scenario's files and bytes; the bad-input tests need no motion.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest
from ax12_emulator import AX12Bus, Servo, ServoModel
from hw_helpers import PRESENT, check_every_command_was_safe

from evogait.cli import main
from evogait.live.calibrate import servo_test_plan
from evogait.recording import load_recording
from evogait.robot.bioloid_a.constants import READY_POSE_TICKS
from evogait.servotest import servo_test
from evogait.transfer.calibration import Calibration, save_calibration

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")

JOINTS = (11, 13)
LATENCY_S = {11: 0.005, 13: 0.040}
MODELS = {
    11: ServoModel(latency_s=LATENCY_S[11], tau_s=0.04),
    13: ServoModel(latency_s=LATENCY_S[13], tau_s=0.04, deadband_ticks=2),
}
SPEED_CAP = 300
ROWS = len(servo_test().offsets)  # 114 goal rows a joint at one slope
STOP_AT_SYNC = (1 + ROWS) + 1 + 20  # joint 1's ramp and rows, joint 2's ramp, 20 rows
LATENCY = ("--latency-ms", "100")


def _cli(args: list[str], pid_fn=None) -> tuple[int, str, str]:  # noqa: ANN001
    """``python -m evogait.cli ARGS``; ``pid_fn(pid)`` is called once it started."""
    process = subprocess.Popen(
        [sys.executable, "-m", "evogait.cli", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    if pid_fn is not None:
        pid_fn(process.pid)
    out, err = process.communicate(timeout=120)
    return process.returncode, out, err


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    """Run 1 (SIGINT during joint 2), then run 2 (the same command) on the same folder."""
    folder = tmp_path_factory.mktemp("calibrate")
    cal = save_calibration(Calibration(speed_cap=SPEED_CAP), folder / "cal.json")
    out = folder / "out"
    argv = ["calibrate", "--port", str(folder / "ttyAX12"), "--out", str(out),
            "--calibration", str(cal), "--joints", ",".join(map(str, JOINTS)),
            "--slopes", "32", *LATENCY]  # fmt: skip
    result = {"out": out, "cal": Calibration(speed_cap=SPEED_CAP), "cal_path": cal}
    with AX12Bus(folder, positions=PRESENT, tau_s=0.03, servo_models=MODELS) as emu:
        code, stdout, stderr = _cli(
            argv, lambda pid: emu.arm_signal(pid, signal.SIGINT, 0x83, STOP_AT_SYNC)
        )
        files = sorted(p.name for p in out.iterdir())
        result["first"] = {"code": code, "stderr": stderr, "syncs": emu.syncs(),
                           "torque": emu.torque(), "files": files}  # fmt: skip
    first = out / "servo_11.json"
    result["before"] = (first.read_bytes(), first.stat().st_mtime_ns)
    with AX12Bus(folder, positions=PRESENT, tau_s=0.03, servo_models=MODELS) as emu:
        code, stdout, stderr = _cli(argv)
        result["second"] = {"code": code, "stdout": stdout, "stderr": stderr,
                            "syncs": emu.syncs(), "torque": emu.torque()}  # fmt: skip
    result["after"] = (first.read_bytes(), first.stat().st_mtime_ns)
    result["recs"] = {j: load_recording(out / f"servo_{j:02d}.json") for j in JOINTS}
    return result


class _Seen:
    """What ``check_every_command_was_safe`` reads of an emulator: its sync writes."""

    def __init__(self, syncs: list[dict]) -> None:
        self._syncs = syncs

    def syncs(self) -> list[dict]:
        return self._syncs


def _rows(syncs: list[dict], joint_index: int) -> np.ndarray:
    """The goal rows (after the ramp) of the joint_index-th joint played in one run."""
    start = joint_index * (1 + ROWS)
    rows = syncs[start + 1 : start + 1 + ROWS]
    return np.asarray([[s[i][0] for i in range(1, 19)] for s in rows])


def _expected(joint: int) -> np.ndarray:
    rows = np.tile(np.asarray(READY_POSE_TICKS), (ROWS, 1))
    rows[:, joint - 1] += servo_test((32,)).offsets
    return rows


def test_interrupt_during_joint_2_torque_off_and_only_joint_1_written(scenario):
    first = scenario["first"]
    assert first["code"] == 130, first["stderr"]
    lines = first["stderr"].strip().splitlines()
    assert "Traceback" not in first["stderr"]
    last = lines[-1]
    assert last.startswith("evogait: error: joint 2 of 2 (servo 13, r_knee): interrupted")
    assert "torque is off on all servos" in last and "rerun the same command" in last
    assert set(first["torque"].values()) == {0}  # every servo's torque register
    assert first["files"] == ["calibrate.json", "servo_11.json"]  # no partial joint 2


def test_rerun_goes_on_from_joint_2_and_leaves_joint_1_untouched(scenario):
    second = scenario["second"]
    assert second["code"] == 0, second["stderr"]
    assert scenario["after"] == scenario["before"]  # same bytes, same mtime
    err = second["stderr"]
    assert "joint 1 of 2: servo 11 (r_hip_pitch) already recorded, skipped" in err
    assert "joint 2 of 2: servo 13 (r_knee) testing" in err
    assert "joint 2 of 2: servo 13 (r_knee) done" in err
    assert "torque is off on all servos" in second["stdout"]
    assert set(second["torque"].values()) == {0}
    assert len(second["syncs"]) == 1 + ROWS  # joint 2 only
    manifest = json.loads((scenario["out"] / "calibrate.json").read_text())
    assert manifest["format"] == "evogait-calibrate" and manifest["robot"] == "bioloid-a"
    assert manifest["joints"] == list(JOINTS) and manifest["done"] == list(JOINTS)
    assert manifest["slopes"] == [32] and manifest["moving_speed"] == SPEED_CAP
    assert manifest["calibration"] == scenario["cal"].to_dict()
    assert manifest["calibration_file"] == str(scenario["cal_path"])
    assert manifest["evogait_version"]


def test_every_goal_row_sent_is_ready_pose_plus_servotest_offsets(scenario):
    first, second = scenario["first"]["syncs"], scenario["second"]["syncs"]
    sent = {11: _rows(first, 0), 13: _rows(second, 0)}
    for joint in JOINTS:
        assert (sent[joint] == _expected(joint)).all(), joint
        rec = scenario["recs"][joint]
        assert (rec.goal_ticks == _expected(joint)).all(), joint


def test_every_sync_write_is_within_limits_and_the_speed_cap(scenario):
    for run in ("first", "second"):
        check_every_command_was_safe(_Seen(scenario[run]["syncs"]), scenario["cal"])
        speeds = {speed for sync in scenario[run]["syncs"][1:] for _, speed in sync.values()}
        assert SPEED_CAP in speeds and max(speeds) <= SPEED_CAP


def test_recordings_are_step_recordings_of_the_tested_servo_only(scenario):
    from evogait.identify.replay import segments

    for joint in JOINTS:
        rec = scenario["recs"][joint]
        assert rec.kind == "step" and rec.sampled_ids == (joint,)
        assert rec.position_ticks.shape[1] == 1 and rec.sample_t_s.shape[0] > 100
        assert rec.settings["test"] == "servo" and rec.settings["servo_id"] == joint
        assert rec.settings["slopes"] == [32] and rec.settings["moving_speed"] == SPEED_CAP
        assert set(rec.goal_slope.tolist()) == {32}
        assert len(segments(rec)) == 1  # one per slope


def _onset_s(rec, joint: int) -> tuple[float, float]:  # noqa: ANN001
    """Median over the big steps (+-20 ticks) of the time from the goal row to the first
    sample that moved, and the largest read bracket (the samples two before it)."""
    t, pos = rec.sample_t_s[:, 0], rec.position_ticks[:, 0]
    onsets, brackets = [], []
    for row in (1, 2, 3, 4):
        i = int(np.searchsorted(t, rec.goal_t_s[row]))
        j = i + int(np.flatnonzero(pos[i:] != pos[i - 1])[0])
        onsets.append(t[j] - rec.goal_t_s[row])
        brackets.append(t[j] - t[max(0, j - 2)])
    return float(np.median(onsets)), float(np.max(brackets))


def test_the_recorded_onset_reflects_the_emulated_latency(scenario):
    onset, bracket = {}, {}
    for joint in (11, 13):
        rec = scenario["recs"][joint]
        onset[joint], bracket[joint] = _onset_s(rec, joint)
        # never before the dead time; at most the dead time, the first tick of motion
        # (20 ticks, tau 40 ms: 1 ms), the reads around it and the bus' scheduling
        assert onset[joint] >= LATENCY_S[joint] - 0.001, (joint, onset[joint])
        assert onset[joint] <= LATENCY_S[joint] + 0.001 + bracket[joint] + 0.015, (
            joint, onset[joint], bracket[joint],
        )  # fmt: skip
    difference = onset[13] - onset[11]
    assert 0.035 - 0.015 <= difference <= 0.035 + 0.015 + bracket[13], (onset, bracket)


def test_a_dead_band_servo_settles_short_of_its_goal(scenario):
    for joint, band in ((11, 0), (13, 2)):
        rec = scenario["recs"][joint]
        t, pos = rec.sample_t_s[:, 0], rec.position_ticks[:, 0]
        goals = rec.goal_ticks[:, joint - 1]
        for row in (1, 2, 3, 4):  # +20, 0, -20, 0: each held 0.35 s
            settled = pos[int(np.searchsorted(t, rec.goal_t_s[row + 1])) - 1]
            step = np.sign(goals[row] - goals[row - 1])
            assert settled == goals[row] - step * band, (joint, row, settled)


def test_emulated_servo_model_dead_time_and_dead_band():
    servo = Servo(13, 240.0, tau_s=0.04, latency_s=0.03, deadband_ticks=2)
    servo.write(30, (260).to_bytes(2, "little"), now=100.0)
    assert servo.word(30) == 260 and servo.table[24] == 1  # register and torque at once
    servo.refresh(100.029)
    assert servo.word(36) == 240  # dead time: not moving yet
    servo.refresh(100.07)  # one tau after the goal acts
    assert servo.word(36) == round(260 - 20 * np.exp(-1))
    servo.refresh(101.0)
    assert servo.word(36) == 258  # within the dead band, from below
    servo.write(30, (240).to_bytes(2, "little"), now=101.0)
    servo.refresh(101.02)
    assert servo.word(36) == 258
    servo.refresh(102.0)
    assert servo.word(36) == 242  # from above
    plain = Servo(13, 240.0, tau_s=0.04)  # no model: the first-order law at once
    plain.write(30, (260).to_bytes(2, "little"), now=100.0)
    plain.refresh(100.04)
    assert plain.word(36) == round(260 - 20 * np.exp(-1))


def _refused(argv: list[str], capsys) -> str:  # noqa: ANN001
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    (line,) = err.strip().splitlines()
    assert line.startswith("evogait: error: ") and "Traceback" not in err
    return line


def test_bad_inputs_exit_2_with_one_line(tmp_path, capsys):
    port = str(tmp_path / "ttyUSB9")  # no such port: every refusal comes before it
    out = tmp_path / "out"
    base = ["calibrate", "--port", port, "--out", str(out), *LATENCY]
    assert "--joints" in _refused([*base, "--joints", "19"], capsys)
    assert "--joints" in _refused([*base, "--joints", "9,9"], capsys)
    assert "--slopes" in _refused([*base, "--slopes", "33"], capsys)
    assert "--slopes" in _refused([*base, "--slopes", "x"], capsys)
    assert "does not exist" in _refused([*base, "--joints", "13"], capsys)  # the port
    assert not out.exists()
    upper = list(Calibration().upper)
    upper[12] = READY_POSE_TICKS[12] + 5
    cal = save_calibration(Calibration(upper=tuple(upper)), tmp_path / "cal.json")
    line = _refused([*base, "--joints", "13", "--calibration", str(cal)], capsys)
    assert "r_knee (servo 13)" in line and "limits" in line
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    line = _refused(["calibrate", "--port", port, "--out", str(other)], capsys)
    assert "calibrate.json" in line and (other / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


def test_a_partial_or_foreign_file_is_refused_never_overwritten(scenario, tmp_path, capsys):
    port = str(tmp_path / "ttyUSB9")
    args = ["--joints", ",".join(map(str, JOINTS)), "--calibration", str(scenario["cal_path"])]
    cases = {
        "partial": lambda d: (d / "servo_11.json").write_bytes(
            (d / "servo_11.json").read_bytes()[:5000]
        ),
        "foreign": lambda d: shutil.copy(d / "servo_13.json", d / "servo_11.json"),
        "stranger": lambda d: (d / "servo_11.txt").write_text("?"),
    }
    for what, spoil in cases.items():
        folder = tmp_path / what
        shutil.copytree(scenario["out"], folder)
        spoil(folder)
        before = {p.name: p.read_bytes() for p in folder.iterdir()}
        line = _refused(["calibrate", "--port", port, "--out", str(folder), *args], capsys)
        assert "servo_11" in line, (what, line)
        assert {p.name: p.read_bytes() for p in folder.iterdir()} == before, what
    # the same slopes, all done: nothing to do, the port is never opened
    assert main(["calibrate", "--port", port, "--out", str(scenario["out"]), *args]) == 0
    assert "nothing to do" in capsys.readouterr().out
    # other slopes than the folder's
    line = _refused(["calibrate", "--port", port, "--out", str(scenario["out"]), *args,
                     "--slopes", "16,32"], capsys)  # fmt: skip
    assert "slopes 32, not 16,32" in line


def test_a_joint_test_outside_the_limits_is_refused_before_the_bus():
    upper = list(Calibration().upper)
    upper[12] = READY_POSE_TICKS[12] + 19
    from evogait.transfer.errors import LimitError

    with pytest.raises(LimitError, match=r"r_knee \(servo 13\).*260"):
        servo_test_plan(Calibration(upper=tuple(upper)), 13, (32,))
    plan, slopes = servo_test_plan(Calibration(), 13, (16, 32))
    assert plan.num_steps == 2 * ROWS and slopes == [16] * ROWS + [32] * ROWS
    assert plan.speed == Calibration().speed_cap and plan.delays_ms.sum() == 2 * 5696
    assert (plan.ticks[:, 12] - READY_POSE_TICKS[12] == servo_test((16, 32)).offsets).all()


def test_sigterm_between_joints_switches_the_held_torque_off(tmp_path):
    # Torque is held between joints: a stop in the next joint's pings must switch it off.
    out = tmp_path / "out"
    argv = ["calibrate", "--port", str(tmp_path / "ttyAX12"), "--out", str(out),
            "--joints", "9,11", *LATENCY]  # fmt: skip
    with AX12Bus(tmp_path, positions=PRESENT, tau_s=0.03) as emu:
        num_servos = 18  # joint 1's preflight pings each servo once; joint 2's come next
        code, _, stderr = _cli(
            argv, lambda pid: emu.arm_signal(pid, signal.SIGTERM, 0x01, num_servos + 1)
        )
        received, torque = emu.received, emu.torque()
    assert code == 130, stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("evogait: error: joint 2 of 2 (servo 11, r_hip_pitch): interrupted")
    assert "torque is off on all servos" in last and "1 of 2 joints recorded" in last
    assert set(torque.values()) == {0}
    pings = [k for k, r in enumerate(received) if r.instruction == 0x01]
    torque_off = bytes([24, 0])  # WRITE 0 to Torque Enable (24)
    offs = [k for k, r in enumerate(received) if r.instruction == 0x03 and r.params == torque_off]
    assert offs and min(offs) > pings[num_servos]  # held until the stop, then off
    assert sorted({received[k].servo_id for k in offs}) == list(range(1, 19))
    assert sorted(p.name for p in out.iterdir()) == ["calibrate.json", "servo_09.json"]


def test_progress_is_a_bar_on_a_terminal():
    from io import StringIO

    from rich.console import Console

    from evogait.cli.calibrate import calibrate_progress
    from evogait.live.calibrate import CalibrateProgress

    screen = StringIO()
    with calibrate_progress(Console(file=screen, force_terminal=True, width=120)) as show:
        show(CalibrateProgress(1, 3, 9, "r_hip_roll", "skipped", 1.0, 14.0))
        show(CalibrateProgress(2, 3, 11, "r_hip_pitch", "testing", 0.5, 10.0))
    text = screen.getvalue()
    assert "joint 2 of 3" in text and "servo 11 r_hip_pitch" in text and "1/3" in text
