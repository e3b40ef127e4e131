"""The health check of a playing robot (``bus.HealthMonitor``) on the emulated bus of a
real pseudo-terminal: every servo is read back at least once in every HEALTH_INTERVAL_S
of ``evogait play`` and ``evogait drive``, and an overload alarm on any one servo (each
of the Type A's 18 in turn) ends the run within that interval: one line of error naming
the servo, exit status 2, torque off on all servos, no row sent after it."""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest
from ax12_emulator import AX12Bus
from hw_helpers import LATENCY, PRESENT

from evogait.cli import main
from evogait.live.health import HEALTH_INTERVAL_S
from evogait.live.registers import ADDR_PRESENT_POSITION, ADDR_TORQUE_ENABLE
from evogait.robot import default_robot

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
IDS = range(1, 19)
ROBOT = default_robot()


def _run(capsys, argv: list[str]) -> tuple[int, str]:
    capsys.readouterr()
    code = main(argv)
    return code, capsys.readouterr().err


def _play(emu: AX12Bus, gait_file, cycles: int) -> list[str]:
    return ["play", str(gait_file), "--port", str(emu.path), *LATENCY, "--cycles", str(cycles)]


def _drive(emu: AX12Bus, keys: str) -> list[str]:
    return ["drive", "--port", str(emu.path), *LATENCY, "--keys", keys]


def _health_reads(answers, start: float, end: float) -> dict[int, list[float]]:
    """Per servo, when the bus answered a health read (2 bytes of present position)."""
    reads: dict[int, list[float]] = {i: [] for i in IDS}
    for t, servo_id, address, data in answers:
        if address == ADDR_PRESENT_POSITION and len(data) == 2 and start <= t <= end:
            reads[servo_id].append(t)
    return reads


def _assert_every_servo_read_in_every_interval(received, answers) -> None:
    syncs = [r.time for r in received if r.instruction == 0x83][1:]  # after the ramp
    start, end = syncs[0], syncs[-1]
    assert end - start > 3 * HEALTH_INTERVAL_S  # long enough to say something
    reads = _health_reads(answers, start, end + HEALTH_INTERVAL_S)
    for servo_id, times in reads.items():
        edges = np.asarray([start, *times, end])
        assert np.diff(edges).max() <= HEALTH_INTERVAL_S, (servo_id, np.diff(edges).max())


def test_play_reads_every_servo_in_every_interval(tmp_path, gait_file, capsys):
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        code, err = _run(capsys, _play(emu, gait_file, 10))  # 10 x 0.25 s
        received, answers = emu.received, emu.answers
    assert code == 0, err
    _assert_every_servo_read_in_every_interval(received, answers)


def test_drive_reads_every_servo_in_every_interval_walking_and_standing(tmp_path, capsys):
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        code, err = _run(capsys, _drive(emu, "up*3,none*4,left*2"))
        received, answers = emu.received, emu.answers
    assert code == 0, err
    _assert_every_servo_read_in_every_interval(received, answers)


def _assert_alarm_ended_the_run(emu_state, servo_id: int, onset_sync: int, code: int, err: str):
    received, answers, torque = emu_state
    (index,) = ROBOT.index([servo_id])
    lines = [line for line in err.strip().splitlines() if line.startswith("evogait: error: ")]
    assert code == 2 and len(lines) == 1 and lines[0] == err.strip().splitlines()[-1], err
    pattern = (
        rf"evogait: error: servo {servo_id} \((\w+)\) reports overload error during [\w -]+\d*"
        r"; torque is off on all servos"
    )
    match = re.fullmatch(pattern, lines[0])
    assert match, lines[0]
    assert match[1] == ROBOT.joint_names[index]
    assert set(torque.values()) == {0}
    syncs = [r.time for r in received if r.instruction == 0x83]
    onset = syncs[onset_sync - 1]  # the emulator sets the alarm on this sync write
    torque_off = [
        r.time
        for r in received
        if r.instruction == 0x03 and r.params[:2] == bytes([ADDR_TORQUE_ENABLE, 0])
    ]
    assert torque_off and torque_off[0] - onset <= HEALTH_INTERVAL_S, torque_off[0] - onset
    assert max(syncs) < torque_off[0]  # no row after the alarm was read
    seen = [t for t, i, _, _ in answers if i == servo_id and t >= onset]
    assert seen and seen[0] - onset <= HEALTH_INTERVAL_S


@pytest.mark.parametrize("servo_id", IDS)
def test_an_overload_on_any_servo_ends_play_within_the_interval(
    tmp_path, gait_file, capsys, servo_id
):
    # in cycle 1 (10 rows of 25 ms a cycle); servos 1 and 2 in cycle 3, after the times
    # the old one-servo-per-cycle check read them (ends of cycles 1 and 2)
    onset = 4 + servo_id % 7 if servo_id > 2 else 23 + servo_id
    with AX12Bus(tmp_path, positions=PRESENT, overload_after_syncs=(servo_id, onset)) as emu:
        code, err = _run(capsys, _play(emu, gait_file, 12))  # 3 s if nothing stops it
        state = emu.received, emu.answers, emu.torque()
    _assert_alarm_ended_the_run(state, servo_id, onset, code, err)


# Every servo is read in every interval of a drive (the test above), so an alarm on any
# of them is seen; these are the first servo (read in the fade-in), the second, a middle
# one and the last (each ended in the entry), as play is checked for all 18 above.
@pytest.mark.parametrize("servo_id", (1, 2, 10, 18))
def test_an_overload_on_any_servo_ends_a_drive_within_the_interval(tmp_path, capsys, servo_id):
    # forward's entry (syncs 2-14) or fade_in (15-42); servo 1 in the fade_in, after the
    # old one-servo-per-piece check read it (the end of the entry)
    onset = 6 + 2 * servo_id if servo_id > 1 else 30
    with AX12Bus(tmp_path, positions=PRESENT, overload_after_syncs=(servo_id, onset)) as emu:
        code, err = _run(capsys, _drive(emu, "up*6"))
        state = emu.received, emu.answers, emu.torque()
    _assert_alarm_ended_the_run(state, servo_id, onset, code, err)
