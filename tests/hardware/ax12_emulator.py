"""An emulated bus of AX-12 servos behind a real pseudo-terminal (Protocol 1.0).

A thread reads instruction bytes from the pty master, resynchronises on 0xFF 0xFF,
checks checksums and answers status packets for PING / READ / WRITE (not for the
broadcast ID, and never for SYNC WRITE, which it applies). Each servo keeps a 50-byte
control table; its present position moves toward the goal at the moving speed
(0.111 rpm per unit, times ``time_scale`` so tests run fast). A goal outside the CW/CCW
angle limits (addresses 6/8) is not applied and sets the angle-limit error bit.
Writing a goal switches torque on, as on the real servo.

With ``tau_s`` set, servos follow their goal with a known first-order response instead
(the moving speed is then ignored): a goal written at t_goal when the servo is at p0
gives present = goal + (p0 - goal) * exp(-(t - t_goal) / tau_s), rounded to whole ticks
when read (time.monotonic of the emulator's process, the same clock as the player's).
READs of 36..43 answer plausible values: position; speed = the response's rate in AX-12
units (0.111 rpm); load = the position error over the compliance slope, in 0.1 %
units; both with bit 10 set for the CW (decreasing) direction; voltage 12.0 V (42);
temperature 35 °C (43).

Per-servo models: ``servo_models={13: ServoModel(latency_s=0.03, tau_s=0.04,
deadband_ticks=2)}`` gives a servo its own law (the others keep ``tau_s``): a dead time
(a goal written at t shows in the goal register at once but acts from t + latency_s),
a first-order time constant (None: the moving-speed law) and a dead band (the servo stops
moving once |goal - position| <= deadband_ticks, on the side it came from; it does not
move at all for a goal that close). Real time, like ``tau_s``; unused, nothing changes.

Faults: ``silent_ids`` never answer (as if unplugged); ``drop_after_syncs=N`` closes
the master and removes the device link after the N-th SYNC WRITE (the port vanishes
mid-gait); ``overload_after_syncs=(ID, N)`` sets that servo's overload error bit after
the N-th SYNC WRITE; ``silent_after_syncs=(IDS, N)`` makes those servos stop answering
(and applying anything) after the N-th SYNC WRITE (power or cable lost mid-gait);
``arm_signal(pid, signum, instruction, count)`` makes the bus
send a signal to a process (the player) when the count-th packet of that instruction
arrives, before answering it (a Ctrl-C at an exact moment of the exchange).

Inspection: ``received`` (every instruction packet, timed), ``bytes_in`` (every byte that
reached the bus, whole packets or not) and ``answers`` (every READ answered: the time the
emulator took the reading and the bytes it sent) answer from the child's state.
"""

from __future__ import annotations

import contextlib
import gc
import math
import multiprocessing
import os
import select
import signal
import threading
import time
import tty
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

TICKS_PER_S_PER_UNIT = 0.111 * 6.0 / (300.0 / 1023.0)
FULL_SPEED_UNITS = 532  # "0 = no speed control": the AX-12's own top speed
ERR_ANGLE, ERR_CHECKSUM, ERR_OVERLOAD, ERR_INSTRUCTION = 0x02, 0x10, 0x20, 0x40


def checksum(body: bytes) -> int:
    """~(ID + LEN + INST/ERR + params) & 0xFF."""
    return (~sum(body)) & 0xFF


def instruction_packet(servo_id: int, instruction: int, params: bytes = b"") -> bytes:
    """0xFF 0xFF ID LEN INST P.. CHK."""
    body = bytes([servo_id, len(params) + 2, instruction]) + params
    return b"\xff\xff" + body + bytes([checksum(body)])


@dataclass(frozen=True)
class ServoModel:
    """One servo's own response (``AX12Bus(servo_models=...)``; module docstring)."""

    latency_s: float = 0.0
    """Dead time: a goal written at t acts from t + latency_s."""
    tau_s: float | None = None
    """First-order time constant; None: the moving-speed law (times ``time_scale``)."""
    deadband_ticks: float = 0.0
    """The servo stops once within this many ticks of its goal."""


@dataclass
class Servo:
    """One emulated AX-12."""

    servo_id: int
    position: float = 512.0
    table: bytearray = field(default_factory=lambda: bytearray(50))
    angle_error: bool = False
    overload: bool = False
    tau_s: float | None = None
    t_goal: float = 0.0
    p0: float = 512.0
    latency_s: float = 0.0
    deadband_ticks: float = 0.0
    goal_act: float = 512.0
    """The goal the servo acts on (the goal register's, ``latency_s`` later)."""
    pending: list[tuple[float, int]] = field(default_factory=list)
    """Goals written but not yet acting: (time they act, goal)."""

    def __post_init__(self) -> None:
        t = self.table
        t[0:2] = (12).to_bytes(2, "little")  # model number 12 = AX-12
        t[2] = 24  # firmware
        t[3] = self.servo_id
        t[4] = 1  # 1 Mbps
        t[5] = 250
        t[6:8] = (0).to_bytes(2, "little")  # CW limit
        t[8:10] = (1023).to_bytes(2, "little")  # CCW limit
        t[14:16] = (1023).to_bytes(2, "little")
        t[16] = 2
        t[26], t[27], t[28], t[29] = 1, 1, 32, 32
        t[30:32] = int(self.position).to_bytes(2, "little")
        t[34:36] = (1023).to_bytes(2, "little")
        t[42], t[43] = 120, 35
        t[48] = 32
        self.goal_act = float(self.word(30))

    def word(self, address: int) -> int:
        return int.from_bytes(self.table[address : address + 2], "little")

    @property
    def limits(self) -> tuple[int, int]:
        return self.word(6), self.word(8)

    def _law(self, now: float) -> float:
        """The first-order law toward the acting goal, stopped by the dead band."""
        assert self.tau_s is not None
        goal, band = self.goal_act, self.deadband_ticks
        start = self.p0 - goal
        if abs(start) <= band:  # a goal within the dead band: no motion
            return self.p0
        x = goal + start * math.exp(-max(0.0, now - self.t_goal) / self.tau_s)
        return goal + math.copysign(band, start) if abs(x - goal) <= band else x

    def _act(self, now: float) -> None:
        """Let the goals whose dead time is over (by ``now``) act, in order."""
        while self.pending and self.pending[0][0] <= now:
            t_act, goal = self.pending.pop(0)
            if self.tau_s is not None and self.table[24]:
                self.p0 = self.position = self._law(t_act)
                self.t_goal = t_act
            self.goal_act = float(goal)

    def _stopped(self) -> bool:
        """Within the dead band of the acting goal (never, without a dead band)."""
        return self.deadband_ticks > 0 and abs(self.goal_act - self.position) <= (
            self.deadband_ticks + 1e-9
        )

    def first_order(self, now: float) -> float:
        """The first-order law's position at ``now``."""
        self._act(now)
        return self._law(now)

    def step(self, dt: float, time_scale: float) -> None:
        if not self.table[24]:
            return
        if self.tau_s is not None:
            self.position = self.first_order(time.monotonic())
            moving = abs(self.goal_act - self.position) > max(0.5, self.deadband_ticks)
            self.table[46] = int(moving)
            return
        self._act(time.monotonic())
        goal, speed, band = self.goal_act, self.word(32), self.deadband_ticks
        rate = (speed or FULL_SPEED_UNITS) * TICKS_PER_S_PER_UNIT * time_scale
        delta = goal - self.position
        if abs(delta) > band:
            delta -= math.copysign(band, delta)  # stop at the dead band's edge
            move = max(-rate * dt, min(rate * dt, delta))
            self.position += move
        self.table[46] = int(abs(goal - self.position) > max(0.5, band))

    def refresh(self, now: float | None = None) -> None:
        """Present position, speed, load (36..41) from the model at ``now`` (default: this
        moment; time.monotonic)."""
        speed_ticks_s = 0.0
        if self.tau_s is not None and self.table[24]:
            self.position = self.first_order(time.monotonic() if now is None else now)
            if not self._stopped():
                speed_ticks_s = (self.goal_act - self.position) / self.tau_s
        elif self.table[24] and self.table[46]:
            direction = 1.0 if self.goal_act > self.position else -1.0
            speed_ticks_s = direction * (self.word(32) or FULL_SPEED_UNITS) * TICKS_PER_S_PER_UNIT
        self.table[36:38] = int(round(self.position)).to_bytes(2, "little")
        self.table[38:40] = _signed_word(speed_ticks_s / TICKS_PER_S_PER_UNIT)
        error = (self.goal_act - self.position) if self.table[24] else 0.0
        slope = max(1, self.table[28])
        self.table[40:42] = _signed_word(1023.0 * error / slope)

    def error_byte(self) -> int:
        return (ERR_ANGLE if self.angle_error else 0) | (ERR_OVERLOAD if self.overload else 0)

    def write(self, address: int, data: bytes, now: float | None = None) -> None:
        """Apply a write at ``now`` (default: this moment); a goal outside the angle limits
        sets the error bit instead."""
        end = address + len(data)
        touches_goal = address <= 31 and end > 30
        if touches_goal:
            now = time.monotonic() if now is None else now
            if not self.table[24] and self.latency_s > 0:
                self.pending.clear()  # limp: until the goal acts, hold where it hangs
                self.goal_act = self.position
            if self.tau_s is not None:
                self.p0 = self.first_order(now) if self.table[24] else self.position
                self.position = self.p0
                self.t_goal = now
        merged = self._merged(address, data)
        if touches_goal:  # touches Goal Position
            goal = int.from_bytes(bytes(merged[30:32]), "little")
            low = int.from_bytes(bytes(merged[6:8]), "little")
            high = int.from_bytes(bytes(merged[8:10]), "little")
            if low <= goal <= high:
                self.angle_error = False
                merged[24] = 1  # a goal switches torque on
                if self.latency_s > 0:
                    self.pending.append((now + self.latency_s, goal))  # type: ignore[operator]
                else:
                    self.goal_act = float(goal)
            else:
                self.angle_error = True
                merged[30:32] = self.table[30:32]
        if address <= 24 < end and not merged[24]:  # torque off: limp where it is
            self.pending.clear()
        self.table[:] = merged

    def _merged(self, address: int, data: bytes) -> bytearray:
        copy = bytearray(self.table)
        copy[address : address + len(data)] = data
        return copy


def _signed_word(value: float) -> bytes:
    """AX-12 speed/load: magnitude 0..1023 in bits 0-9, bit 10 set when negative (CW)."""
    magnitude = min(1023, int(round(abs(value))))
    return (magnitude | (0x400 if value < 0 and magnitude else 0)).to_bytes(2, "little")


@dataclass
class Received:
    """One instruction packet the bus saw."""

    time: float
    servo_id: int
    instruction: int
    params: bytes
    raw: bytes = b""
    """The whole packet as received, header and checksum included."""


class AX12Bus:
    """Emulated servos on a pty; ``path`` is the device to open (a symlink to the slave).

    The servos run in a forked child process (a real bus is another device: it must not
    wait for the GIL of the process that plays the gait). The methods below ask the
    child for a snapshot; after the ``with`` block they answer from the last one.
    """

    def __init__(
        self,
        folder: Path,
        ids: range | list[int] = range(1, 19),
        positions: dict[int, float] | None = None,
        silent_ids: tuple[int, ...] = (),
        limits: dict[int, tuple[int, int]] | None = None,
        drop_after_syncs: int | None = None,
        overload_after_syncs: tuple[int, int] | None = None,
        silent_after_syncs: tuple[tuple[int, ...], int] | None = None,
        time_scale: float = 20.0,
        tau_s: float | None = None,
        servo_models: dict[int, ServoModel] | None = None,
    ) -> None:
        models = servo_models or {}
        self.servos = {}
        for i in ids:
            if i in silent_ids:
                continue
            model = models.get(i, ServoModel(tau_s=tau_s))
            self.servos[i] = Servo(
                i,
                float((positions or {}).get(i, 512)),
                tau_s=model.tau_s,
                latency_s=model.latency_s,
                deadband_ticks=model.deadband_ticks,
            )
        for servo_id, (low, high) in (limits or {}).items():
            self.servos[servo_id].table[6:8] = low.to_bytes(2, "little")
            self.servos[servo_id].table[8:10] = high.to_bytes(2, "little")
        self.time_scale = time_scale
        self.drop_after_syncs = drop_after_syncs
        self.overload_after_syncs = overload_after_syncs
        self.silent_after_syncs = silent_after_syncs
        self._muted: set[int] = set()
        self._bytes_in = 0
        self._answers: list[tuple[float, int, int, bytes]] = []
        self._received: list[Received] = []
        self._bad_checksums = 0
        self._dropped = False
        self.lock = threading.Lock()
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.path = Path(folder) / "ttyAX12"
        self.path.symlink_to(os.ttyname(self.slave))
        self._conn: Any = None
        self._process: Any = None
        self._last: dict[str, Any] | None = None
        self._armed: tuple[int, int, int, int] | None = None

    # ------------------------------------------------------------- lifecycle
    def __enter__(self) -> AX12Bus:
        context = multiprocessing.get_context("fork")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=self._child, args=(child,), daemon=True)
        self._process.start()
        os.close(self.master)  # the child owns the master: closing it there hangs up
        return self

    def __exit__(self, *exc: object) -> None:
        with contextlib.suppress(Exception):
            self._last = self._ask("state")
            self._conn.send("stop")
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.kill()
        self.path.unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            os.close(self.slave)

    def _ask(self, what: str) -> dict[str, Any]:
        if self._last is not None and not self._process.is_alive():
            return self._last
        self._conn.send(what)
        return self._conn.recv()

    def _child(self, conn: Any) -> None:
        # A forked child inherits the whole heap of the test process (late in a full run,
        # millions of objects): a full garbage collection here would walk all of it,
        # copying its pages, and hold the bus silent for longer than a status packet's
        # timeout. Frozen, the inherited objects are never collected in the child.
        gc.freeze()
        os.close(self.slave)
        self._run(conn)

    def _drop(self) -> None:
        if not self._dropped:
            self._dropped = True
            self.path.unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                os.close(self.master)

    def _snapshot(self) -> dict[str, Any]:
        return {
            "received": list(self._received),
            "bad_checksums": self._bad_checksums,
            "bytes_in": self._bytes_in,
            "answers": list(self._answers),
            "muted": sorted(self._muted),
            "dropped": self._dropped,
            "torque": {i: s.table[24] for i, s in self.servos.items()},
            "goals": {i: s.word(30) for i, s in self.servos.items()},
            "positions": {i: int(round(s.position)) for i, s in self.servos.items()},
            "tables": {i: bytes(s.table) for i, s in self.servos.items()},
        }

    # ------------------------------------------------------------ inspection
    @property
    def received(self) -> list[Received]:
        """Every instruction packet seen, in order."""
        return self._ask("state")["received"]

    @property
    def dropped(self) -> bool:
        """True once the port was made to vanish (drop_after_syncs)."""
        return self._ask("state")["dropped"]

    @property
    def bytes_in(self) -> int:
        """Bytes that reached the bus (read from the pty master), packets or not."""
        return self._ask("state")["bytes_in"]

    @property
    def answers(self) -> list[tuple[float, int, int, bytes]]:
        """Every READ answered: (time of the reading, servo ID, address, data sent)."""
        return self._ask("state")["answers"]

    @property
    def muted(self) -> list[int]:
        """The servos that went silent (silent_after_syncs)."""
        return self._ask("state")["muted"]

    @property
    def bad_checksums(self) -> int:
        """Packets whose checksum was wrong."""
        return self._ask("state")["bad_checksums"]

    def syncs(self) -> list[dict[int, tuple[int, int]]]:
        """Every SYNC WRITE of goal+speed seen: [{id: (goal, speed)}, ...]."""
        out = []
        for packet in self.received:
            if packet.instruction != 0x83:
                continue
            address, length = packet.params[0], packet.params[1]
            assert (address, length) == (30, 4), (address, length)
            groups = packet.params[2:]
            entry = {}
            for k in range(0, len(groups), length + 1):
                g = groups[k : k + length + 1]
                entry[g[0]] = (g[1] | g[2] << 8, g[3] | g[4] << 8)
            out.append(entry)
        return out

    def arm_signal(
        self, pid: int, signum: int = signal.SIGINT, instruction: int = 0x01, count: int = 1
    ) -> None:
        """Send ``signum`` to ``pid`` when the count-th ``instruction`` packet arrives."""
        self._conn.send(("arm", pid, signum, instruction, count))
        assert self._conn.recv() == "armed"

    def torque(self) -> dict[int, int]:
        """Torque Enable (24) of every servo."""
        return self._ask("state")["torque"]

    def goals(self) -> dict[int, int]:
        """Goal Position (30) of every servo."""
        return self._ask("state")["goals"]

    def tables(self) -> dict[int, bytes]:
        """The control table (50 bytes) of every servo."""
        return self._ask("state")["tables"]

    def positions(self) -> dict[int, int]:
        """Present position of every servo, rounded."""
        return self._ask("state")["positions"]

    # --------------------------------------------------------------- the bus
    def _run(self, conn: Any) -> None:
        buffer = bytearray()
        last = time.monotonic()
        while True:
            watch = [conn] if self._dropped else [self.master, conn]
            try:
                ready, _, _ = select.select(watch, [], [], 0.002)
            except (OSError, ValueError):
                return
            now = time.monotonic()
            for servo in self.servos.values():
                servo.step(now - last, self.time_scale)
            last = now
            if conn in ready:
                try:
                    message = conn.recv()
                except EOFError:
                    return
                if message == "stop":
                    return
                if isinstance(message, tuple) and message[0] == "arm":
                    self._armed = tuple(message[1:])  # type: ignore[assignment]
                    conn.send("armed")
                    continue
                conn.send(self._snapshot())
            if self._dropped or self.master not in ready:
                continue
            try:
                chunk = os.read(self.master, 4096)
            except OSError:
                self._drop()
                continue
            self._bytes_in += len(chunk)
            buffer += chunk
            while not self._dropped:
                packet = self._take_packet(buffer)
                if packet is None:
                    break
                self._handle(*packet)

    def _take_packet(self, buffer: bytearray) -> tuple[int, int, bytes, bool, bytes] | None:
        while True:
            start = buffer.find(b"\xff\xff")
            if start < 0:
                del buffer[:-1]
                return None
            del buffer[:start]
            # Header may repeat (0xFF 0xFF 0xFF ...): the ID is the first non-0xFF byte.
            while len(buffer) > 2 and buffer[2] == 0xFF:
                del buffer[0]
            if len(buffer) < 4:
                return None
            length = buffer[3]
            if length < 2:
                del buffer[:2]
                continue
            if len(buffer) < length + 4:
                return None
            raw = bytes(buffer[: length + 4])
            body = raw[2:-1]
            ok = raw[-1] == checksum(body)
            del buffer[: length + 4]
            return body[0], body[2], body[3:], ok, raw

    def _reply(self, servo: Servo, params: bytes = b"", error: int | None = None) -> None:
        err = servo.error_byte() if error is None else error
        body = bytes([servo.servo_id, len(params) + 2, err]) + params
        with contextlib.suppress(OSError):
            os.write(self.master, b"\xff\xff" + body + bytes([checksum(body)]))

    def _handle(self, servo_id: int, instruction: int, params: bytes, ok: bool, raw: bytes) -> None:
        with self.lock:
            arrived = time.monotonic()  # a SYNC WRITE's goals apply at this very time
            self._received.append(Received(arrived, servo_id, instruction, params, raw))
            if self._armed and instruction == self._armed[2]:
                seen = sum(1 for r in self._received if r.instruction == instruction)
                if seen == self._armed[3]:
                    with contextlib.suppress(OSError):
                        os.kill(self._armed[0], self._armed[1])
                    time.sleep(0.05)  # the signal lands while the player awaits the answer
            if not ok:
                self._bad_checksums += 1
                if servo_id in self.servos:
                    self._reply(self.servos[servo_id], error=ERR_CHECKSUM)
                return
            if instruction == 0x83 and servo_id == 0xFE:  # SYNC WRITE: apply, no reply
                address, length = params[0], params[1]
                groups = params[2:]
                for k in range(0, len(groups) - length, length + 1):
                    target = self.servos.get(groups[k])
                    if target is not None and target.servo_id not in self._muted:
                        target.write(address, bytes(groups[k + 1 : k + 1 + length]), arrived)
                syncs = sum(1 for r in self._received if r.instruction == 0x83)
                if self.overload_after_syncs and syncs >= self.overload_after_syncs[1]:
                    self.servos[self.overload_after_syncs[0]].overload = True
                if self.silent_after_syncs and syncs >= self.silent_after_syncs[1]:
                    self._muted |= set(self.silent_after_syncs[0])
                if self.drop_after_syncs is not None and syncs >= self.drop_after_syncs:
                    self._drop()
                return
            targets = (
                list(self.servos.values()) if servo_id == 0xFE else [self.servos.get(servo_id)]
            )
            for servo in targets:
                if servo is None or servo.servo_id in self._muted:
                    continue  # nobody with that ID (or gone silent): silence
                if instruction == 0x01:  # PING
                    pass
                elif instruction == 0x02:  # READ address, length
                    now = time.monotonic()
                    servo.refresh(now)
                    address, length = params[0], params[1]
                    if servo_id != 0xFE:
                        data = bytes(servo.table[address : address + length])
                        self._answers.append((now, servo.servo_id, address, data))
                        self._reply(servo, data)
                    continue
                elif instruction == 0x03:  # WRITE address, data...
                    servo.write(params[0], params[1:])
                else:
                    if servo_id != 0xFE:
                        self._reply(servo, error=ERR_INSTRUCTION)
                    continue
                if servo_id != 0xFE:
                    self._reply(servo)


def interrupt_after_syncs(emu: AX12Bus, argv: list[str], count: int = 15) -> tuple[int, str]:
    """Run ``python -m evogait.cli ARGV`` on ``emu``, send SIGINT after ``count`` sync
    writes, and return (exit status, stderr)."""
    import signal
    import subprocess
    import sys

    process = subprocess.Popen(
        [sys.executable, "-m", "evogait.cli", *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 20
    while len(emu.syncs()) < count and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    assert len(emu.syncs()) >= count, process.communicate(timeout=5)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=10)
    return process.returncode, stderr
