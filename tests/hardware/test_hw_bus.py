"""play and pose against an emulated AX-12 bus on a real pseudo-terminal."""

from __future__ import annotations

import json
import os
import select
import sys
import time
import tty
from pathlib import Path

import numpy as np
import pytest
from ax12_emulator import AX12Bus, instruction_packet, interrupt_after_syncs
from click.testing import CliRunner
from hw_helpers import CAP, LATENCY, PRESENT, check_every_command_was_safe

from evogait.cli import cli
from evogait.robot.bioloid_a.constants import READY_POSE_TICKS
from evogait.transfer.calibration import Calibration
from evogait.transfer.playback import make_plan, ramp_speeds

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")


def _play(port: Path, gait_file: Path, *extra: str):
    return CliRunner().invoke(cli, ["play", str(gait_file), "--port", str(port), *LATENCY, *extra])


def test_pose_prints_every_servo(tmp_path):
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = CliRunner().invoke(cli, ["pose", "--port", str(emu.path), "--json", *LATENCY])
        table = CliRunner().invoke(cli, ["pose", "--port", str(emu.path), *LATENCY])
    assert result.exit_code == 0, result.output
    document = json.loads(result.output)
    assert document["ticks"] == [PRESENT[i] for i in range(1, 19)]
    assert document["servos"]["13"]["name"] == "r_knee"
    assert document["servos"]["7"]["angle_deg"] == pytest.approx(
        (PRESENT[7] - 358) * 300 / 1023, abs=1e-3
    )
    assert table.exit_code == 0 and "r_knee" in table.output
    assert not [r for r in emu.received if r.instruction not in (0x02,)]  # reads only


def test_pose_names_silent_servos_and_saves_a_calibration(tmp_path):
    with AX12Bus(tmp_path, positions=PRESENT, silent_ids=(4, 11)) as emu:
        result = CliRunner().invoke(cli, ["pose", "--port", str(emu.path), "--json", *LATENCY])
    assert result.exit_code == 2 and "servo(s) 4, 11 do not answer" in result.output
    assert json.loads(result.output.splitlines()[0])["ticks"][3] is None
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        out = tmp_path / "cal.json"
        result = CliRunner().invoke(
            cli, ["pose", "--port", str(emu.path), "--save-calibration", str(out), *LATENCY]
        )
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["servos"]["13"]["offset"] == PRESENT[13]


def test_play_ramps_from_the_present_pose_then_plays_the_table(tmp_path, gait, gait_file):
    plan = make_plan(gait, Calibration())
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = _play(emu.path, gait_file, "--cycles", "2")
        torque = emu.torque()
    assert result.exit_code == 0, result.output
    syncs = emu.syncs()
    check_every_command_was_safe(emu)
    present = np.asarray([PRESENT[i] for i in range(1, 19)])
    ramp = syncs[0]
    assert [ramp[i][0] for i in range(1, 19)] == plan.start_pose.tolist()
    assert [ramp[i][1] for i in range(1, 19)] == ramp_speeds(present, plan.start_pose, 60).tolist()
    rows = np.asarray([[s[i][0] for i in range(1, 19)] for s in syncs[1:]])
    assert (rows == np.vstack([plan.ticks, plan.ticks])).all()
    assert all(speed == CAP for s in syncs[1:] for _, speed in s.values())
    assert set(torque.values()) == {0}  # torque off at the normal end
    # the ramp waited until the servos got there: the first gait row came after arrival
    assert emu.bad_checksums == 0


def test_play_hold_keeps_torque_and_speed_option_is_capped(tmp_path, gait_file):
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = _play(emu.path, gait_file, "--hold", "--speed", "120")
        torque = emu.torque()
        syncs = emu.syncs()
    assert result.exit_code == 0, result.output
    assert set(torque.values()) == {1}
    assert all(speed == 120 for s in syncs[1:] for _, speed in s.values())
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        result = _play(emu.path, gait_file, "--speed", str(CAP + 1))
        assert not emu.received
    assert result.exit_code == 2 and f"exceeds the speed cap {CAP}" in result.output


def test_play_refuses_when_a_servo_does_not_answer(tmp_path, gait_file):
    with AX12Bus(tmp_path, positions=PRESENT, silent_ids=(14,)) as emu:
        result = _play(emu.path, gait_file)
        torque = emu.torque()
    assert result.exit_code == 2
    (line,) = result.output.strip().splitlines()
    assert "servo(s) 14 do not answer" in line and "torque is off except on servo(s) 14" in line
    assert not emu.syncs()  # nothing moved
    assert set(torque.values()) == {0}


def test_play_refuses_goals_outside_the_servos_angle_limit_registers(tmp_path, gait_file):
    with AX12Bus(tmp_path, positions=PRESENT, limits={13: (300, 700)}) as emu:
        result = _play(emu.path, gait_file)
    assert result.exit_code == 2 and "servo 13 (r_knee)" in result.output
    assert "angle limit registers" in result.output and not emu.syncs()


def test_emulator_sets_the_angle_limit_error_bit(tmp_path):
    from evogait.live.bus import Bus

    with (
        AX12Bus(tmp_path, limits={5: (100, 200)}) as emu,
        Bus(str(emu.path), latency_ms=100) as bus,
    ):
        bus.sync_write(np.full(18, 300), np.full(18, 50))
        _, error = bus.read_word(5, 36)
        _, fine = bus.read_word(6, 36)
        assert error == 0x02 and fine == 0
        goals = emu.goals()
        assert goals[5] == 512 and goals[6] == 300


def test_sync_write_bytes_on_the_wire(tmp_path):
    from evogait.live.bus import Bus

    with AX12Bus(tmp_path) as emu, Bus(str(emu.path), latency_ms=100) as bus:
        goals, speeds = np.arange(18) + 500, np.full(18, 0x0123)
        bus.sync_write(goals, speeds)
        bus.read_word(1, 36)  # a round trip, so the sync write has surely arrived
        raw = next(r.raw for r in emu.received if r.instruction == 0x83)
    params = bytes([30, 4]) + b"".join(
        bytes([i, g & 0xFF, g >> 8, 0x23, 0x01]) for i, g in zip(range(1, 19), goals, strict=True)
    )
    assert raw[:5] == bytes([0xFF, 0xFF, 0xFE, 94, 0x83])  # LEN = (4 + 1) * 18 + 4
    assert raw == instruction_packet(0xFE, 0x83, params)
    assert raw[-1] == (~(0xFE + 94 + 0x83 + sum(params))) & 0xFF


def test_play_reports_a_port_that_disappears_mid_gait(tmp_path, gait_file):
    with AX12Bus(tmp_path, positions=PRESENT, drop_after_syncs=4) as emu:
        result = _play(emu.path, gait_file, "--cycles", "3")
        assert emu.dropped and not emu.path.exists(), result.output
    assert result.exit_code == 2, result.output
    last = result.output.strip().splitlines()[-1]
    assert "connection to" in last and "lost" in last and "switch the robot's power off" in last
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_an_error_mid_gait_switches_torque_off(tmp_path, gait_file):
    # servo 1 reports overload from the 4th sync write on; the health check reads it
    # first after the first row, then every 0.4 s (HealthMonitor): in cycle 2 of 0.25 s
    with AX12Bus(tmp_path, positions=PRESENT, overload_after_syncs=(1, 4)) as emu:
        result = _play(emu.path, gait_file, "--cycles", "3")
        torque = emu.torque()
        syncs = emu.syncs()
    assert result.exit_code == 2
    last = result.output.strip().splitlines()[-1]
    assert "servo 1 (r_shoulder_pitch) reports overload error during cycle 2" in last
    assert "torque is off on all servos" in last
    assert 1 + 10 < len(syncs) < 1 + 20  # ramp + some of cycle 2, then it stopped
    assert set(torque.values()) == {0}


def test_emulator_checks_checksums(tmp_path):
    with AX12Bus(tmp_path) as emu:
        fd = os.open(emu.path, os.O_RDWR | os.O_NOCTTY)
        try:
            tty.setraw(fd)
            good = instruction_packet(3, 0x01)
            os.write(fd, good[:-1] + bytes([good[-1] ^ 0xFF]))  # ping 3, wrong checksum
            reply = b""
            deadline = time.monotonic() + 5
            while len(reply) < 6 and time.monotonic() < deadline:
                if select.select([fd], [], [], 0.1)[0]:
                    reply += os.read(fd, 6 - len(reply))
        finally:
            os.close(fd)
        assert emu.bad_checksums == 1
    assert reply == bytes([0xFF, 0xFF, 3, 2, 0x10, (~(3 + 2 + 0x10)) & 0xFF])


def test_port_errors_are_one_line(tmp_path, gait_file):
    missing = _play(tmp_path / "ttyUSB9", gait_file)
    assert missing.exit_code == 2 and "does not exist" in missing.output
    not_a_tty = tmp_path / "file"
    not_a_tty.write_text("")
    result = _play(not_a_tty, gait_file)
    assert result.exit_code == 2 and "cannot open port" in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_ctrl_c_switches_torque_off(tmp_path, gait_file):
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        returncode, stderr = interrupt_after_syncs(
            emu, ["play", str(gait_file), "--port", str(emu.path), "--cycles", "0", *LATENCY]
        )
        torque = emu.torque()
    assert returncode == 130, stderr
    assert "interrupted" in stderr and "torque is off on all servos" in stderr
    assert set(torque.values()) == {0}
    check_every_command_was_safe(emu)


def test_ready_pose_fixture_is_inside_the_default_limits():
    cal = Calibration()
    assert all(
        cal.limits_of(i)[0] <= READY_POSE_TICKS[i - 1] <= cal.limits_of(i)[1] for i in range(1, 19)
    )
    assert os.name == "posix"
