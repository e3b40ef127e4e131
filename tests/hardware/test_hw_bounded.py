"""Every wait on the bus is bounded: bus settings are checked before a port is opened, a
status packet, a whole exchange and a write to the port each have a finite limit, and a
servo that goes silent mid-gait ends play/record with one line, torque-off sent, exit 2."""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import sys
import threading
import time
import tty

import numpy as np
import pytest
from ax12_emulator import AX12Bus, instruction_packet
from hw_helpers import LATENCY, PRESENT

from evogait.cli import main
from evogait.errors import InputError
from evogait.live.bus import (
    BAUD_RATES,
    EXCHANGE_SLACK_MS,
    LATENCY_RANGE_MS,
    MAX_STALL_CREDIT_MS,
    MAX_STATUS_BYTES,
    Bus,
    packet_timeout_ms,
)
from evogait.live.errors import BusSettingsError, ConnectionLostError, ServoError
from evogait.live.registers import ADDR_TORQUE_ENABLE

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
BAD_LATENCY = ["nan", "inf", "-inf", "0", "256"]
BAD_MASS = ["nan", "inf", "0.05", "11"]


# ------------------------------------------------------------------ library: Bus settings
@pytest.mark.parametrize(
    ("baud", "latency_ms", "needle"),
    [
        (1_000_000, float("nan"), "latency_ms must be a finite number in 1..255"),
        (1_000_000, float("inf"), "got inf"),
        (1_000_000, float("-inf"), "got -inf"),
        (1_000_000, 0, "got 0"),
        (1_000_000, 0.5, "got 0.5"),
        (1_000_000, 256, "got 256"),
        (1_000_000, np.float64("nan"), "latency_ms must be a finite number"),
        (1_000_000, "16", "latency_ms must be a number of ms"),
        (1_000_000, True, "latency_ms must be a number of ms"),
        (1_000_000, None, "latency_ms must be a number of ms"),
        (float("nan"), 16, "baud nan is not one the SDK opens a port at"),
        (float("inf"), 16, "baud inf"),
        (0, 16, "baud 0"),
        (-1_000_000, 16, "baud -1000000"),
        (5, 16, "baud 5"),
        (1_000_000.5, 16, "baud 1000000.5"),
        (True, 16, "baud must be a whole number"),
        ("1000000", 16, "baud must be a whole number"),
    ],
)
def test_bus_refuses_bad_settings_in_one_line_before_opening(tmp_path, baud, latency_ms, needle):
    """Defence in depth for library callers: a NaN latency would make every status-packet
    timeout NaN (never reached), so a silent servo would be awaited forever."""
    with AX12Bus(tmp_path) as emu:
        with pytest.raises(BusSettingsError) as info:
            Bus(str(emu.path), baud=baud, latency_ms=latency_ms)
        assert emu.bytes_in == 0
    message = str(info.value)
    assert needle in message and "\n" not in message, message
    assert isinstance(info.value, InputError)


def test_bus_accepts_the_whole_range_and_keeps_numbers_as_numbers(tmp_path):
    low, high = LATENCY_RANGE_MS
    for baud in (BAUD_RATES[0], 1_000_000.0, np.int64(1_000_000), BAUD_RATES[-1]):
        for latency in (low, 16, np.float32(16.5), high):
            bus = Bus(str(tmp_path / "ttyUSB9"), baud=baud, latency_ms=latency)
            assert type(bus.baud) is int and bus.baud == int(baud)
            assert type(bus.latency_ms) is float and bus.latency_ms == float(latency)


def test_packet_timeout_is_finite_and_bounded():
    worst = packet_timeout_ms(BAUD_RATES[0], LATENCY_RANGE_MS[1], MAX_STATUS_BYTES)
    assert worst == pytest.approx(10_000 / 9600 * 259 + 2 * 255 + 2)
    assert math.isfinite(worst) and worst < 1000.0
    # a packet length outside 0..MAX_STATUS_BYTES cannot stretch it
    assert packet_timeout_ms(9600, 255, 10**9) == worst
    assert packet_timeout_ms(1_000_000, 16, 6) == pytest.approx(0.06 + 34)


def test_the_sdk_port_uses_the_checked_latency_and_bounds_any_timeout(tmp_path):
    with AX12Bus(tmp_path) as emu:
        for latency in (1, 100, 255):
            with Bus(str(emu.path), latency_ms=latency) as bus:
                port = bus._port
                port.setPacketTimeout(6)
                assert port.packet_timeout == pytest.approx(6 * 0.01 + 2 * latency + 2)
                start = port.packet_start_time
                assert port.exchange_end_ms == pytest.approx(
                    start + 2 * port.packet_timeout + EXCHANGE_SLACK_MS
                )
                bound = packet_timeout_ms(1_000_000, latency, MAX_STATUS_BYTES)
                for msec in (float("nan"), float("inf"), -1.0, 0.0, 1e12):
                    port.setPacketTimeoutMillis(msec)
                    assert port.packet_timeout == bound, msec
                assert bus.read_word(13, 36)[0] == 512  # still talks


def test_a_stall_of_this_process_mid_exchange_does_not_lose_the_answer(tmp_path):
    """The player is descheduled right after a request (a loaded machine): the servo's
    answer waits in the port, and the exchange bound, which measures the bus' time, must
    not call the servo silent. A stall longer than the bound's credit still ends it."""
    with AX12Bus(tmp_path) as emu, Bus(str(emu.path), latency_ms=16) as bus:
        port = bus._port
        exchange_ms = 2 * packet_timeout_ms(1_000_000, 16, 8) + EXCHANGE_SLACK_MS
        read_port = port.readPort
        stalls: list[float] = []

        def stalled(length: int):
            if stalls and stalls[-1] > 0:
                time.sleep(stalls[-1])  # the first read after the request comes late
                stalls.append(0.0)
            return read_port(length)

        port.readPort = stalled
        stalls.append(3 * exchange_ms / 1000)
        assert bus.read(13, 36, 2, retries=0)[0] == [0, 2]  # 512, no retry needed
        assert port.stall_credit_ms >= 3 * exchange_ms
        # a stall beyond the credit: the exchange bound still ends the wait
        stalls.append((MAX_STALL_CREDIT_MS + 2 * exchange_ms) / 1000)
        start = time.monotonic()
        with pytest.raises(ServoError, match="servo 13 .r_knee. does not answer"):
            bus.read(13, 36, 2, retries=0)
        assert time.monotonic() - start < (MAX_STALL_CREDIT_MS + 3 * exchange_ms) / 1000 + 2
        port.readPort = read_port
        assert bus.read_word(13, 36)[0] == 512  # the late answer skipped, still talks


def _run_with_limit(fn, limit_s: float):
    """Run ``fn`` in a thread; (finished, seconds, result or exception)."""
    box: dict[str, object] = {}

    def target() -> None:
        try:
            box["result"] = fn()
        except BaseException as error:  # noqa: BLE001 - handed to the test
            box["result"] = error

    thread = threading.Thread(target=target, daemon=True)
    start = time.monotonic()
    thread.start()
    thread.join(limit_s)
    return not thread.is_alive(), time.monotonic() - start, box.get("result")


@contextlib.contextmanager
def _raw_pty(tmp_path):
    """A pseudo-terminal with nothing behind it: (master fd, path of the slave)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = tmp_path / "ttyRAW"
    path.symlink_to(os.ttyname(slave))
    try:
        yield master, path
    finally:
        path.unlink()
        for fd in (master, slave):
            with contextlib.suppress(OSError):
                os.close(fd)


def test_a_babbling_bus_does_not_hold_an_exchange(tmp_path):
    """Status packets of another ID arrive without a pause: the SDK's receive loop skips
    them without looking at the clock, so only the bus' exchange bound ends the read."""
    babble = instruction_packet(99, 0x00, b"\x00\x00") * 200  # well-formed, ID 99
    with _raw_pty(tmp_path) as (master, path):
        stop = threading.Event()

        def talk() -> None:
            os.set_blocking(master, False)
            while not stop.is_set():
                with contextlib.suppress(BlockingIOError, OSError):
                    os.write(master, babble)
                with contextlib.suppress(BlockingIOError, OSError):
                    os.read(master, 4096)  # take the requests, as a bus does

        talker = threading.Thread(target=talk, daemon=True)
        talker.start()
        try:
            with Bus(str(path), latency_ms=16) as bus:
                done, seconds, result = _run_with_limit(lambda: bus.read_word(13, 36), 20)
        finally:
            stop.set()
            talker.join(5)
    assert done, "the read hangs while the bus babbles"
    assert isinstance(result, ServoError), result
    assert "servo 13 (r_knee) does not answer" in str(result) and "\n" not in str(result)
    exchange_s = (2 * packet_timeout_ms(1_000_000, 16, 8) + EXCHANGE_SLACK_MS) / 1000
    assert seconds < 2 * exchange_s + 5.0  # two tries; generous for a loaded machine


def test_a_port_that_stops_taking_bytes_does_not_hold_a_write(tmp_path):
    """Nobody reads the pty: once its buffer is full a write would block forever."""
    with _raw_pty(tmp_path) as (_, path), Bus(str(path), latency_ms=16) as bus:

        def flood() -> None:
            for _ in range(100_000):  # ~10 MB; the pty holds some 20 kB
                bus.sync_write(np.full(18, 512), np.full(18, 50))

        done, _, result = _run_with_limit(flood, 60)
    assert done, "a write blocks forever on a port that takes no bytes"
    assert isinstance(result, ConnectionLostError), result
    assert "lost during a sync write" in str(result) and "\n" not in str(result)
    assert bus.lost


# ------------------------------------------------------------------ the CLI: refused first
def _commands(port: str, gait_file, out) -> dict[str, list[str]]:
    return {
        "play": ["play", str(gait_file), "--port", port],
        "pose": ["pose", "--port", port],
        "record": ["record", str(gait_file), "--port", port, "--out", str(out)],
    }


@pytest.mark.parametrize("latency", BAD_LATENCY)
def test_a_bad_latency_is_refused_before_any_byte(tmp_path, capsys, gait_file, latency):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        for name, argv in _commands(str(emu.path), gait_file, out).items():
            code = main([*argv, f"--latency-ms={latency}"])
            err = capsys.readouterr().err
            assert code == 2, (name, err)
            (line,) = err.strip().splitlines()
            assert line.startswith("evogait: error: ") and "--latency-ms" in line, line
            assert emu.bytes_in == 0, name
    assert not out.exists()


@pytest.mark.parametrize("mass", BAD_MASS)
def test_a_bad_mass_is_refused_before_any_byte(tmp_path, capsys, gait_file, mass):
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        argv = _commands(str(emu.path), gait_file, out)["record"]
        code = main([*argv, *LATENCY, f"--mass={mass}"])
        err = capsys.readouterr().err
        assert emu.bytes_in == 0
    assert code == 2, err
    (line,) = err.strip().splitlines()
    assert line.startswith("evogait: error: ") and "--mass" in line, line
    assert not out.exists()


# ------------------------------------------------------------------ a servo goes silent
def _cli(argv: list[str], limit_s: float) -> tuple[int, str, float]:
    start = time.monotonic()
    process = subprocess.Popen(
        [sys.executable, "-m", "evogait.cli", *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        _, stderr = process.communicate(timeout=limit_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail(f"{argv[0]} still runs after {limit_s} s with a silent servo")
    return process.returncode, stderr, time.monotonic() - start


def _torque_offs(emu: AX12Bus, after: float) -> set[int]:
    return {
        r.servo_id
        for r in emu.received
        if r.time >= after and r.instruction == 0x03 and r.params == bytes([ADDR_TORQUE_ENABLE, 0])
    }


def _silence_time(emu: AX12Bus, syncs: int) -> float | None:
    """When the bus saw the ``syncs``-th SYNC WRITE (the servos went silent); None if it
    never did (on a loaded machine a 34 ms status timeout can end the run before)."""
    times = [r.time for r in emu.received if r.instruction == 0x83]
    return times[syncs - 1] if len(times) >= syncs else None


# (command, silent servos, what the one line names): the health check after each cycle
# reads one servo round-robin (servo 1 after cycle 1); the recorder reads its sampled
# servos (9..18, the legs) between rows.
SILENT = {
    "play, power lost": ("play", tuple(range(1, 19)), "stopped answering during cycle 1"),
    # every servo is read within HEALTH_INTERVAL_S (0.5 s): in cycle 1 or 2 of 0.25 s
    "play, one servo": ("play", (3,), "servo 3 (r_shoulder_roll) stopped answering during cycle "),
    "record, a sampled servo": ("record", (13,), "servo 13 (r_knee) stopped answering during"),
    "record, power lost": ("record", tuple(range(1, 19)), "stopped answering during"),
}


SILENT_RUNS = [(case, None) for case in SILENT] + [
    ("play, one servo", "100"),
    ("record, a sampled servo", "100"),
]


@pytest.mark.parametrize(("case", "latency"), SILENT_RUNS)
def test_a_servo_that_goes_silent_mid_gait_ends_the_run(tmp_path, gait_file, case, latency):
    """--cycles 0 plays until Ctrl-C: only the silence can end it. It must end in one
    line, exit 2, torque-off sent to every servo and taken by those that answer. (A
    silent bus costs 2 tries x (2 x latency + 2 ms) per servo to switch off: 7 s at
    --latency-ms 100, hence the default latency for the power-lost cases.)"""
    command, silent, needle = SILENT[case]
    out = tmp_path / "rec.json"
    with AX12Bus(tmp_path, positions=PRESENT, silent_after_syncs=(silent, 4)) as emu:
        argv = _commands(str(emu.path), gait_file, out)[command] + ["--cycles", "0"]
        if latency is not None:
            argv += ["--latency-ms", latency]
        code, stderr, seconds = _cli(argv, 120)
        silence = _silence_time(emu, 4)
        torque, offs, muted = emu.torque(), _torque_offs(emu, silence or 0.0), emu.muted
    assert code == 2, stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("evogait: error: ") and "Traceback" not in stderr, line
    assert offs == set(range(1, 19)) and "torque is off" in line  # whatever ended it
    if silence is None:  # a loaded machine: a status packet came late before the silence
        assert latency is None and ("does not answer" in line or "do not answer" in line), line
        return
    assert muted == sorted(silent)
    # at the default 34 ms status timeout a loaded machine may make an answering servo
    # late first: the run must still end, in one line naming a servo that did not answer
    assert needle in line if latency is not None else "answer" in line, line
    if len(silent) == 18:
        assert "torque is off except on servo(s) 1, 2, 3," in line or "port lost" in line
    else:
        ids = ", ".join(map(str, silent))
        assert f"torque is off except on servo(s) {ids}, which did not answer" in line, line
    assert "switch the robot's power off" in line
    assert offs == set(range(1, 19))  # torque-off was sent to every servo
    assert all(torque[i] == 0 for i in range(1, 19) if i not in silent)
    if command == "record":
        assert "written to" in line or "nothing recorded yet" in line, line
