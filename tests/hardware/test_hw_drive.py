"""Live steering (live.steering) on the emulated AX-12 bus behind a real pseudo-terminal:
scripted and terminal keys, the pieces in the sent stream, the safety rules of play."""

from __future__ import annotations

import io
import os
import re
import select
import sys
import termios
import threading
import time

import numpy as np
import pytest
from ax12_emulator import AX12Bus, interrupt_after_syncs
from click.testing import CliRunner
from hw_helpers import CAP, LATENCY, PRESENT, check_every_command_was_safe, small_gait

from evogait.cli import cli
from evogait.errors import InputError
from evogait.live.bus import Bus
from evogait.live.errors import ConnectionLostError, PlaybackInterruptedError
from evogait.live.health import HEALTH_INTERVAL_S
from evogait.live.steering import (
    IDLE_CYCLE_S,
    KeyState,
    TerminalKeys,
    drive_robot,
    parse_keys,
    terminal_keys,
)
from evogait.robot.bioloid_a.constants import READY_POSE_TICKS
from evogait.steer import GaitSet, builtin_set
from evogait.steer.gaitset import ROLES
from evogait.steer.pieces import sample, set_pieces, to_ticks
from evogait.steer.timeline import speed_cap_rad_s
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import ramp_speeds

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
READY = np.asarray(READY_POSE_TICKS)
IDS = range(1, 19)


def quick_set() -> GaitSet:
    """Six different short gaits (0.20..0.30 s, legs +-8..18 ticks about the ready pose):
    a drive of a few cycles takes a few seconds."""
    gaits = {role: small_gait(0.2 + 0.02 * k, 10, 8.0 + 2 * k) for k, role in enumerate(ROLES)}
    return GaitSet(gaits, dict.fromkeys(ROLES, "test"), name="quick")


def expected_rows(gaits: GaitSet, played, step_ms: float, speed: int = CAP) -> np.ndarray:
    """The rows the pieces' tick tables give for ``played`` [(role, piece)], computed here
    from steer.pieces ('rest' is the ready pose)."""
    cut = set_pieces(gaits, speed_cap_rad_s(speed))
    rows = []
    for role, name in played:
        if name == "rest":
            rows.append(READY[None, :])
            continue
        times, targets = sample(cut[role].piece(name), step_ms / 1000.0)
        rows.append(to_ticks(targets, Calibration(), times))
    return np.vstack(rows)


def sent(emu: AX12Bus) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(goals (n, 18), speeds (n, 18), arrival times (n,)) of every sync write."""
    syncs = emu.syncs()
    times = np.asarray([r.time for r in emu.received if r.instruction == 0x83])
    goals = np.asarray([[s[i][0] for i in IDS] for s in syncs])
    speeds = np.asarray([[s[i][1] for i in IDS] for s in syncs])
    return goals, speeds, times


def drive(tmp_path, gaits, keys, emu_kwargs=None, **kwargs):
    """drive_robot on a fresh emulated bus; (report or the error, emu, log lines)."""
    lines: list[str] = []
    with (
        AX12Bus(tmp_path, positions=PRESENT, **(emu_kwargs or {})) as emu,
        Bus(str(emu.path), latency_ms=100) as bus,
    ):
        try:
            result = drive_robot(bus, gaits, Calibration(), keys, log_fn=lines.append, **kwargs)
        except HardwareError as error:
            result = error
    return result, emu, lines


# ------------------------------------------------------------------ parse_keys
def test_parse_keys_expands_each_item_to_one_state_per_cycle():
    states = parse_keys("up*4, left*2,down+left*3 ,NONE*2,right,up+right")
    assert [str(s) for s in states] == (
        ["up"] * 4 + ["left"] * 2 + ["down+left"] * 3 + ["none"] * 2 + ["right", "up+right"]
    )
    roles = [s.role for s in states]
    assert roles == (
        ["forward"] * 4 + ["turn-left"] * 2 + ["side-left"] * 3 + [None] * 2
        + ["turn-right", "turn-right"]
    )  # fmt: skip
    assert [s.role for s in parse_keys("down,down+right,left+down")] == [
        "backward",
        "side-right",
        "side-left",
    ]
    assert parse_keys("none")[0] == KeyState() and parse_keys("up*1") == parse_keys("up")


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("", "the key script is empty"),
        ("up*4,,left", "item 2"),
        ("jump*2", "unknown button 'jump'"),
        ("up*0", "N < 1"),
        ("up*x", "is not BUTTON"),
        ("up*-1", "is not BUTTON"),
        ("up+up", "twice"),
        ("up+down", "buttons up+down together steer nothing"),
        ("left+right*2", "together steer nothing"),
        ("up+left+down", "together steer nothing"),
        ("none+up", "unknown button 'none'"),
        ("up*100001", "more than 100000 cycles"),
    ],
)
def test_parse_keys_refuses_bad_text_in_one_line(text, needle):
    with pytest.raises(InputError) as info:
        parse_keys(text)
    assert needle in str(info.value) and "\n" not in str(info.value)


# ------------------------------------------------------------------ terminal keys
def _wait_readable(fd: int) -> None:
    assert select.select([fd], [], [], 2.0)[0]


def test_terminal_keys_read_arrows_from_a_real_pty_and_restore_its_mode(monkeypatch):
    master, slave = os.openpty()
    try:
        monkeypatch.setattr(sys, "stdin", open(slave, closefd=False))  # noqa: SIM115
        before = termios.tcgetattr(slave)
        keys = terminal_keys()
        with keys:
            lflag = termios.tcgetattr(slave)[3]
            assert not lflag & (termios.ICANON | termios.ECHO) and lflag & termios.ISIG
            assert keys.poll() == KeyState()  # nothing pressed yet
            cases = [
                (b"\x1b[A", "up"), (b"\x1b[B", "down"), (b"\x1b[D", "left"),
                (b"\x1b[C", "right"), (b"\x1b[1;2D", "down+left"), (b"\x1b[1;2C", "down+right"),
                (b" ", "none"), (b"\x1bOA", "up"), (b"\x1b[1;5B", "down"), (b"\x1b[d", "down+left"),
                (b"A", "down+left"), (b"D", "down+right"), (b"w", "up"), (b"a", "left"),
                (b"\x1b[A\x1b[C", "right"), (b"x\x1b[2~", "right"),  # other keys: no change
            ]  # fmt: skip
            for data, state in cases:
                os.write(master, data)
                _wait_readable(slave)
                assert str(keys.poll()) == state, data
            os.write(master, b"\x1b[1;2")  # an arrow split across two reads
            _wait_readable(slave)
            assert str(keys.poll()) == "right"
            os.write(master, b"D")
            _wait_readable(slave)
            assert str(keys.poll()) == "down+left"
            os.write(master, b"\x1b[Bq\x1b[A")
            _wait_readable(slave)
            assert keys.poll() is None and keys.poll() is None  # q quits, for good
        assert termios.tcgetattr(slave) == before
        with pytest.raises(RuntimeError), TerminalKeys(slave):
            raise RuntimeError("an error mid-drive")
        assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def test_terminal_keys_refuse_a_stdin_that_is_no_terminal(monkeypatch):
    read, write = os.pipe()
    try:
        for stdin in (io.StringIO("up"), open(read, closefd=False)):  # noqa: SIM115
            monkeypatch.setattr(sys, "stdin", stdin)
            with pytest.raises(InputError, match="stdin is not a terminal.*with --keys"):
                terminal_keys()
    finally:
        os.close(read)
        os.close(write)


# ------------------------------------------------------------------ driving
def test_a_scripted_drive_sends_the_pieces_in_order_within_the_limits(tmp_path):
    """entry, fade_in, loop, fade_out, exit; a direct switch (exit -> entry); release
    (exit, rest); an idle reading; the end of the script while walking (fade_out, exit,
    rest); every row the pieces' tables, at the speed cap, then torque off."""
    gaits, step_ms = quick_set(), 24.0
    report, emu, lines = drive(tmp_path, gaits, parse_keys("up*2,left,none,down+right"))
    played = [
        ("forward", "entry"), ("forward", "fade_in"), ("forward", "loop"),
        ("forward", "fade_out"), ("forward", "exit"),
        ("turn-left", "entry"), ("turn-left", "fade_in"), ("turn-left", "fade_out"),
        ("turn-left", "exit"), ("turn-left", "rest"),
        ("side-right", "entry"), ("side-right", "fade_in"), ("side-right", "fade_out"),
        ("side-right", "exit"), ("side-right", "rest"),
    ]  # fmt: skip
    assert report.played == played, report
    goals, speeds, times = sent(emu)
    present = np.asarray([PRESENT[i] for i in IDS])
    assert goals[0].tolist() == READY.tolist()  # the ramp to the ready pose, slowly
    assert speeds[0].tolist() == ramp_speeds(present, READY, 60).tolist()
    expected = expected_rows(gaits, played, step_ms)
    assert goals.shape == (1 + len(expected), 18) and (goals[1:] == expected).all()
    assert (speeds[1:] == CAP).all()
    check_every_command_was_safe(emu)
    assert set(emu.torque().values()) == {0} and report.torque_off
    # on time: rows step_ms apart within a piece; the idle reading holds the robot still
    cut = set_pieces(gaits, speed_cap_rad_s(CAP))
    durations = [0.0 if n == "rest" else cut[r].piece(n).duration_s for r, n in played]
    span = times[-1] - times[1]
    # never early; late only by health-check reads that overran a step (a loaded machine)
    assert sum(durations) + IDLE_CYCLE_S - 0.05 < span < sum(durations) + IDLE_CYCLE_S + 1.5
    rest = 1 + len(expected_rows(gaits, played[:9], step_ms))  # turn-left's rest row
    assert (goals[rest] == READY).all()
    assert times[rest + 1] - times[rest] > IDLE_CYCLE_S - 0.02  # stood still, then side-right
    assert report.cycles() == {"forward": 3, "turn-left": 2, "side-right": 2}
    assert report.summary.startswith("drove forward 3, turn-left 2, side-right 2 cycle(s); ")
    assert report.summary.endswith("torque off") and report.steps_sent == len(expected)
    assert lines[-1] == "done; torque off on all servos"
    assert [line for line in lines if "(" in line and "servos" not in line] == [
        "forward (up)", "turn-left (left)", "side-right (down+right)"
    ]  # fmt: skip


def test_the_builtin_set_at_a_lower_speed_plans_and_sends_at_that_speed(tmp_path):
    gaits, step_ms, speed = builtin_set(), 48.0, 200
    report, emu, _ = drive(tmp_path, gaits, parse_keys("down+right"), speed=speed, step_ms=step_ms)
    played = [("side-right", p) for p in ("entry", "fade_in", "fade_out", "exit", "rest")]
    assert report.played == played
    goals, speeds, _ = sent(emu)
    expected = expected_rows(gaits, played, step_ms, speed)
    assert (goals[1:] == expected).all() and (speeds[1:] == speed).all()
    # the ramps plan for 200, not the cap: the entry ramp is longer than at the cap
    slow = set_pieces(gaits, speed_cap_rad_s(speed))["side-right"].entry.duration_s
    fast = set_pieces(gaits, speed_cap_rad_s(CAP))["side-right"].entry.duration_s
    assert slow > fast or slow == 0.3  # MIN_RAMP_S
    check_every_command_was_safe(emu)
    assert set(emu.torque().values()) == {0}


def test_refusals_send_nothing(tmp_path):
    bad = quick_set().gaits | {"turn-right": small_gait(amplitude=400.0)}
    cases = [
        (
            builtin_set(),
            {"speed": CAP + 1},
            HardwareError,
            f"`speed` {CAP + 1} exceeds the speed cap {CAP}",
        ),
        (builtin_set(), {"speed": 0}, HardwareError, "`speed` must be at least 1"),
        (builtin_set(), {"step_ms": 0.5}, HardwareError, "`step_ms` must be a number of ms"),
        (GaitSet(bad, dict.fromkeys(ROLES, "t")), {}, LimitError, "turn-right "),
    ]
    for gaits, kwargs, kind, needle in cases:
        error, emu, _ = drive(tmp_path, gaits, parse_keys("up"), **kwargs)
        assert isinstance(error, kind) and needle in str(error), error
        assert "\n" not in str(error)
        assert emu.received == []  # not even a ping


def test_ctrl_c_mid_gait_switches_torque_off(tmp_path):
    stop = threading.Event()
    timer = threading.Timer(1.3, stop.set)  # in forward's fade_in (0.6 s ramp + settle)
    timer.start()
    error, emu, _ = drive(tmp_path, builtin_set(), parse_keys("up*20"), stop=stop)
    timer.cancel()
    assert isinstance(error, PlaybackInterruptedError) and error.exit_code == 130
    assert str(error) == "interrupted: drive stopped; torque is off on all servos"
    assert 5 < len(emu.syncs()) < 60  # stopped mid-gait, between two packets
    assert set(emu.torque().values()) == {0}
    check_every_command_was_safe(emu)


def test_a_servo_that_goes_silent_mid_drive_ends_it_in_one_line(tmp_path):
    # silent from the 10th sync write (in the fade_in); the health check reads every
    # servo at least once in every HEALTH_INTERVAL_S
    error, emu, _ = drive(
        tmp_path, builtin_set(), parse_keys("up*20"), {"silent_after_syncs": ((3,), 10)},
        step_ms=48.0,
    )  # fmt: skip
    assert isinstance(error, ConnectionLostError), error
    assert re.fullmatch(
        r"servo 3 \(r_shoulder_roll\) stopped answering during forward (entry|fade in|loop) "
        r"\(power or cable lost\?\); torque is off except on servo\(s\) 3, which did not "
        r"answer: switch the robot's power off",
        str(error),
    ), error
    torque = emu.torque()
    assert all(torque[i] == 0 for i in IDS if i != 3)
    syncs = [r.time for r in emu.received if r.instruction == 0x83]
    assert syncs[-1] - syncs[9] <= HEALTH_INTERVAL_S  # no row long after it went silent


def test_a_port_that_disappears_mid_drive_ends_it_in_one_line(tmp_path):
    error, emu, _ = drive(tmp_path, builtin_set(), parse_keys("up*20"), {"drop_after_syncs": 8})
    assert isinstance(error, ConnectionLostError) and "\n" not in str(error)
    assert "lost" in str(error) and "switch the robot's power off" in str(error), error
    assert emu.dropped and len(emu.syncs()) == 8


def test_a_drive_from_the_arrow_keys_of_a_pty(tmp_path):
    """Up, held about a second, then q: forward's pieces, the walk ended to the ready
    pose, torque off, the terminal's mode as it was."""
    master, slave = os.openpty()
    before = termios.tcgetattr(slave)
    # the ramp, forward's entry (13 rows), fade_in (8) and one loop (8)
    one_loop = 1 + 13 + 8 + 8

    def press(emu: AX12Bus) -> None:
        deadline = time.monotonic() + 20
        while termios.tcgetattr(slave)[3] & termios.ICANON and time.monotonic() < deadline:
            time.sleep(0.01)  # until the driver has the terminal in cbreak mode
        os.write(master, b"\x1b[A")
        while len(emu.syncs()) < one_loop and time.monotonic() < deadline:
            time.sleep(0.05)
        os.write(master, b"q")

    try:
        with AX12Bus(tmp_path, positions=PRESENT) as emu:
            presser = threading.Thread(target=press, args=(emu,))
            presser.start()
            with Bus(str(emu.path), latency_ms=100) as bus:
                report = drive_robot(bus, quick_set(), Calibration(), TerminalKeys(slave))
            presser.join()
    finally:
        after = termios.tcgetattr(slave)
        os.close(master)
        os.close(slave)
    assert after == before
    names = [name for _, name in report.played]
    assert {role for role, _ in report.played} == {"forward"}
    assert names[:2] == ["entry", "fade_in"] and names[-3:] == ["fade_out", "exit", "rest"]
    assert set(names[2:-3]) <= {"loop"} and names.count("loop") >= 1
    goals, _, _ = sent(emu)
    assert (goals[1:] == expected_rows(quick_set(), report.played, 24.0)).all()
    assert set(emu.torque().values()) == {0}


def test_evogait_drive_on_the_emulated_bus(tmp_path):
    """evogait drive --port DEV --keys SCRIPT: the builtin set's pieces, the summary,
    torque off; without --keys and no terminal, one line before the bus is opened;
    Ctrl-C (a real SIGINT) mid-gait: exit 130, one line, torque off."""
    runner = CliRunner()
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        argv = ["drive", "--port", str(emu.path), *LATENCY]
        result = runner.invoke(cli, [*argv, "--keys", "up,none"])
        no_tty = runner.invoke(cli, argv, input="")
        torque = emu.torque()
    assert result.exit_code == 0, result.output
    played = [("forward", p) for p in ("entry", "fade_in", "fade_out", "exit", "rest")]
    goals, speeds, _ = sent(emu)
    assert (goals[1:] == expected_rows(builtin_set(), played, 24.0)).all()
    assert (speeds[1:] == CAP).all() and set(torque.values()) == {0}
    check_every_command_was_safe(emu)
    summary = re.fullmatch(
        r"drove forward 2 cycle\(s\); (\d+) steps, latest step [\d.]+ ms late; torque off\n",
        result.stdout,
    )
    assert summary and int(summary[1]) == len(goals) - 1, result.stdout
    assert no_tty.exit_code == 2 and len(no_tty.stderr.strip().splitlines()) == 1
    assert "stdin is not a terminal" in no_tty.stderr and "--keys" in no_tty.stderr
    assert len(emu.syncs()) == len(goals)  # the refused run sent nothing
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        argv = ["drive", "--port", str(emu.path), *LATENCY, "--keys", "up*20"]
        code, stderr = interrupt_after_syncs(emu, argv, count=30)
        time.sleep(0.05)
        torque = emu.torque()
    assert code == 130, stderr
    line = stderr.strip().splitlines()[-1]
    assert line == "evogait: error: interrupted: drive stopped; torque is off on all servos"
    assert set(torque.values()) == {0}
    check_every_command_was_safe(emu)
