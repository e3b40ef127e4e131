"""``evogait trials`` on the emulated bus, a simulated robot answering in place of the
operator: each prompt gets the distance its candidate walks in MuJoCo on a perturbed
robot. Every sync write stays inside the calibration's limits and the speed cap, torque
is off at every question and on every exit (normal end, end of input, Ctrl-C in a
trial, a servo error in a trial), the log and the chosen gait are right, a rerun goes on
after the answered trials, and bad input is refused before the port is opened."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from ax12_emulator import AX12Bus
from hw_helpers import LATENCY, PRESENT, check_every_command_was_safe

from evogait.adapt.candidates import Candidate, read_candidates, write_candidates
from evogait.adapt.choose import choose, next_candidate
from evogait.cli import main
from evogait.gait import load_gait, load_gait_file
from evogait.live.trials import cycles_for, parse_answer
from evogait.metrics import fell
from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import simulate
from evogait.sim.scenario import Scenario
from evogait.transfer.calibration import Calibration, save_calibration
from evogait.transfer.playback import make_plan

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
SECONDS = 1.5
SCALES = (1.0, 1.25, 1.6, 2.0)  # the built-in fast walk, slowed down
SIM_SPEEDS = (0.14, 0.22, 0.18, 0.09)  # made up: c01 and c02 promise more than they walk
PROMPT = re.compile(rb"(c\d\d): distance walked forward in cm")
PING, SYNC = 0x01, 0x83


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The candidate set on disk and what each candidate walks on the perturbed robot."""
    folder = tmp_path_factory.mktemp("trials") / "candidates"
    fast = load_gait("fast")
    gaits = [fast.with_period(fast.period_s * s) for s in SCALES]
    cands = [
        Candidate(f"c{i:02d}", g, v, 0.01, (v, 0.002 * i, -0.5 * i))
        for i, (g, v) in enumerate(zip(gaits, SIM_SPEEDS, strict=True))
    ]
    write_candidates(folder, cands, "bioloid-a", {"command": "test"})
    played = [cycles_for(make_plan(g, Calibration()), SECONDS)[1] for g in gaits]
    robot = RobotParams(mass_kg=1.9, floor_friction=0.6)  # heavier, slipperier than nominal
    z_fall, _ = pose.fall_limits(build_model(robot), robot.spec)
    trajs = simulate(gaits, Scenario(robot=robot, duration_s=max(played)))
    answers = {}
    for c, traj, s in zip(cands, trajs, played, strict=True):
        k = min(int(np.searchsorted(traj.time_s, s)), traj.num_samples - 1)
        walked = 100.0 * float(traj.p_pos[k, 0] - traj.p_pos[0, 0])
        answers[c.name] = "f" if fell(traj, z_fall) else f"{walked:.1f}"
    return {"folder": folder, "answers": answers, "played": played, "gaits": gaits}


class Session:
    """``evogait trials`` as a subprocess; stderr read as it comes (prompts end no line)."""

    def __init__(self, emu: AX12Bus, world: dict, out: Path, *extra: str) -> None:
        argv = ["trials", "--port", str(emu.path), "--candidates", str(world["folder"])]
        argv += ["--out", str(out), "--seconds", str(SECONDS), *LATENCY, *extra]
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "evogait.cli", *argv],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )  # fmt: skip
        self.err = b""
        self.lock = threading.Lock()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        while chunk := os.read(self.proc.stderr.fileno(), 4096):
            with self.lock:
                self.err += chunk

    def prompt(self, n: int, timeout: float = 40.0) -> str | None:
        """The candidate named by the n-th prompt (1-based); None if the run ended."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                found = PROMPT.findall(self.err)
            if len(found) >= n and self.err.endswith(b"then answer: "):
                return found[n - 1].decode()
            if self.proc.poll() is not None:
                self.reader.join(5)
                found = PROMPT.findall(self.err)
                return found[n - 1].decode() if len(found) >= n else None
            time.sleep(0.02)
        raise AssertionError(f"no prompt {n} in time: {self.err.decode()[-2000:]}")

    def say(self, text: str) -> None:
        self.proc.stdin.write(text.encode() + b"\n")
        self.proc.stdin.flush()

    def finish(self, timeout: float = 40.0) -> tuple[int, str, str]:
        with __import__("contextlib").suppress(BrokenPipeError):
            self.proc.stdin.close()
        out = self.proc.stdout.read().decode()
        self.proc.wait(timeout)
        self.reader.join(5)
        return self.proc.returncode, out, self.err.decode()


def operate(session: Session, emu: AX12Bus, world: dict, first: int = 1, stop_at=None):
    """Answer every prompt from ``first`` on with the simulated distance; at each one,
    torque must be off on every servo. Returns the candidates asked about."""
    asked, n = [], first
    while (name := session.prompt(n)) is not None:
        assert set(emu.torque().values()) == {0}, (name, emu.torque())
        asked.append(name)
        if stop_at is not None and n == stop_at:
            break
        session.say(world["answers"][name])
        n += 1
    return asked


def replayed(log: dict, world: dict) -> None:
    """Every logged trial is what the choice says after the trials before it."""
    cs = read_candidates(world["folder"]).candidates
    prior = [c.sim_speed_m_s for c in cs]
    desc = [c.descriptor for c in cs]
    tried: dict[int, float] = {}
    for t in log["trials"]:
        assert t["candidate"] == next_candidate(prior, desc, tried), t
        want = world["answers"][t["name"]]
        assert t["answer"] == want
        if want != "f":
            speed = float(want) / 100.0 / world["played"][t["candidate"]]
            assert t["speed_m_s"] == pytest.approx(speed)
        tried[t["candidate"]] = t["speed_m_s"]
        after = choose(prior, desc, tried)
        assert np.allclose(t["after"]["mean_m_s"], after.mean_m_s, atol=1e-6)
        assert len(t["before"]["sd_m_s"]) == len(cs)


def num_trials_played(received) -> int:
    return sum(1 for r in received if r.instruction == PING and r.servo_id == 1)


def test_trials_play_measure_choose_and_stop(tmp_path, world):
    out = tmp_path / "out"
    cal = Calibration(speed_cap=380, ramp_speed=50)  # below the default cap of 400
    cal_file = save_calibration(cal, tmp_path / "mybot.json")
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        session = Session(emu, world, out, "--max-trials", "3", "--calibration", str(cal_file))
        name = session.prompt(1)
        session.say("twelve")  # refused with one line, asked again
        asked = operate(session, emu, world, first=2)  # the re-asked first one again
        code, stdout, stderr = session.finish()
        received, torque = emu.received, emu.torque()
    assert code == 0, stderr
    assert stderr.count("evogait: accepted: the distance walked forward in cm") == 1
    assert "Traceback" not in stderr
    check_every_command_was_safe(emu, cal)
    assert max(speed for sync in emu.syncs() for _, speed in sync.values()) == 380
    assert set(torque.values()) == {0}
    log = json.loads((out / "trials.json").read_text())
    assert [t["name"] for t in log["trials"]] == asked[: len(log["trials"])]
    assert name == asked[0] == "c01"  # the highest prior first
    assert num_trials_played(received) == len(log["trials"]) >= 2
    replayed(log, world)
    reason = log["stopped"]["reason"]
    assert reason in ("reached", "max_trials") and log["stopped"]["after_trials"] == len(asked)
    assert reason == "reached" or len(asked) == 3
    best = max((t for t in log["trials"] if not t["fell"]), key=lambda t: t["speed_m_s"])
    assert log["best"]["name"] == best["name"]
    chosen = json.loads((out / "chosen.json").read_text())
    assert load_gait_file(out / "chosen.json") == world["gaits"][best["candidate"]]
    assert chosen["name"] == best["name"]
    assert chosen["meta"]["made_by"]["trials"] == str(out / "trials.json")
    assert chosen["meta"]["trials"]["measured_speed_m_s"] == best["speed_m_s"]
    assert f"chosen: {best['name']}" in stdout
    # The same command again: nothing is played, nothing changes but the stop line.
    code = main(["trials", "--port", "/dev/null-evogait", "--candidates", str(world["folder"]),
                 "--out", str(out), "--seconds", str(SECONDS), "--max-trials", "3",
                 "--calibration", str(cal_file)])  # fmt: skip
    assert code == 0
    assert json.loads((out / "trials.json").read_text())["trials"] == log["trials"]


def test_ctrl_c_in_a_trial_then_the_rerun_goes_on_after_the_answered(tmp_path, world):
    out = tmp_path / "out"
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        session = Session(emu, world, out)
        first = session.prompt(1)
        emu.arm_signal(session.proc.pid, signal.SIGINT, SYNC, len(emu.syncs()) + 12)
        session.say(world["answers"][first])
        code, _, stderr = session.finish()
        torque = emu.torque()
    assert code == 130, stderr
    (line,) = stderr.strip().splitlines()[-1:]
    assert "interrupted: gait stopped" in line and "torque is off on all servos" in line
    assert "Traceback" not in stderr and set(torque.values()) == {0}
    check_every_command_was_safe(emu)
    log = json.loads((out / "trials.json").read_text())
    assert [t["name"] for t in log["trials"]] == [first]
    assert log["stopped"]["reason"] == "interrupted"
    assert (out / "chosen.json").is_file()
    # The rerun: the answered trial is not played again.
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        session = Session(emu, world, out, "--max-trials", "2")
        asked = operate(session, emu, world)
        code, _, stderr = session.finish()
        received = emu.received
    assert code == 0, stderr
    assert "resuming after 1 answered trial(s)" in stderr
    assert first not in asked
    again = json.loads((out / "trials.json").read_text())
    assert again["trials"][0] == log["trials"][0]
    assert num_trials_played(received) == len(again["trials"]) - 1
    replayed(again, world)  # the same trials as an uninterrupted run
    check_every_command_was_safe(emu)


def test_end_of_input_at_the_question_stops_with_torque_off(tmp_path, world):
    out = tmp_path / "out"
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        session = Session(emu, world, out)
        operate(session, emu, world, stop_at=1)
        code, stdout, stderr = session.finish()  # closes stdin at the first question
        torque = emu.torque()
    assert code == 0, stderr
    assert set(torque.values()) == {0} and "Traceback" not in stderr
    log = json.loads((out / "trials.json").read_text())
    assert log["trials"] == [] and log["stopped"]["reason"] == "operator"
    assert "stopped: end of the operator's input" in stdout
    assert "no candidate walked" in stdout and not (out / "chosen.json").exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_ctrl_c_or_sigterm_at_the_question_stops_with_torque_off(
    tmp_path, world, capsys, monkeypatch, signum
):
    """In this process (no start-up): the signal lands while the operator is asked.

    The process starts with the default handlers, as the command does in a shell (an
    earlier test in the same pytest process may have left its own, e.g. Ray's)."""

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        _signal_at_the_question(tmp_path, world, capsys, monkeypatch, signum)
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


def _signal_at_the_question(tmp_path, world, capsys, monkeypatch, signum) -> None:
    import evogait.cli.trials

    asked = []

    def ask(prompt: str) -> str | None:
        asked.append(emu.torque())
        os.kill(os.getpid(), signum)
        time.sleep(5)  # the signal ends this wait (KeyboardInterrupt)
        raise AssertionError("no interrupt")

    monkeypatch.setattr(evogait.cli.trials, "_ask", ask)
    out = tmp_path / "out"
    with AX12Bus(tmp_path, positions=PRESENT) as emu:
        argv = ["trials", "--port", str(emu.path), "--candidates", str(world["folder"])]
        code = main([*argv, "--out", str(out), "--seconds", str(SECONDS), *LATENCY])
        torque = emu.torque()
    stderr = capsys.readouterr().err
    assert code == 130, stderr
    assert len(asked) == 1 and set(asked[0].values()) == {0}  # off while asking
    (line,) = stderr.strip().splitlines()[-1:]
    assert "interrupted at the question" in line and "torque is off on all servos" in line
    assert set(torque.values()) == {0} and "Traceback" not in stderr
    log = json.loads((out / "trials.json").read_text())
    assert log["trials"] == [] and log["stopped"]["reason"] == "interrupted"
    assert not (out / "chosen.json").exists()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is gone again


def test_a_servo_error_in_a_trial_ends_with_torque_off_and_the_log_kept(tmp_path, world):
    cs = read_candidates(world["folder"]).candidates
    prior, desc = [c.sim_speed_m_s for c in cs], [c.descriptor for c in cs]
    i = next_candidate(prior, desc, {})
    plan = make_plan(cs[i].gait, Calibration())
    onset = 1 + cycles_for(plan, SECONDS)[0] * plan.num_steps + 10  # 10 rows into trial 2
    out = tmp_path / "out"
    with AX12Bus(tmp_path, positions=PRESENT, overload_after_syncs=(13, onset)) as emu:
        session = Session(emu, world, out)
        operate(session, emu, world)
        code, _, stderr = session.finish()
        torque, syncs = emu.torque(), emu.syncs()
    assert code == 2, stderr
    (line,) = stderr.strip().splitlines()[-1:]
    assert line.startswith("evogait: error: ") and "overload" in line
    assert "torque is off on all servos" in line and "Traceback" not in stderr
    assert set(torque.values()) == {0} and len(syncs) >= onset
    log = json.loads((out / "trials.json").read_text())
    assert len(log["trials"]) == 1 and log["stopped"]["reason"] == "error"
    assert "overload" in log["stopped"]["message"]


@pytest.mark.parametrize(
    ("text", "distance_cm", "fell"),
    [("42\n", 42.0, False), (" -3.5 ", -3.5, False), ("f", None, True), ("F\n", None, True)],
)
def test_answers_that_are_taken(text, distance_cm, fell):
    answer = parse_answer(text)
    assert answer is not None and (answer.distance_cm, answer.fell) == (distance_cm, fell)


@pytest.mark.parametrize("text", ["", "\n", "twelve", "42 cm", "nan", "inf", "1e9", "ff"])
def test_answers_that_are_asked_again(text):
    assert parse_answer(text) is None


def _refused(capsys, argv: list[str], needle: str) -> None:
    code = main(["trials", "--port", "/dev/null-evogait", *argv])
    err = capsys.readouterr().err
    assert code == 2, err
    (line,) = err.strip().splitlines()
    assert line.startswith("evogait: error: ") and needle in line, line


def test_bad_input_is_refused_before_the_port_and_destroys_nothing(tmp_path, world, capsys):
    cands = ["--candidates", str(world["folder"])]
    _refused(capsys, ["--candidates", str(tmp_path), "--out", str(tmp_path / "o")], "not a cand")
    other = save_calibration(Calibration(robot="bioloid-a-long"), tmp_path / "long.json")
    _refused(capsys, [*cands, "--out", str(tmp_path / "o"), "--calibration", str(other)],
             "not of bioloid-a")  # fmt: skip
    _refused(capsys, [*cands, "--out", str(tmp_path / "o"), "--max-trials", "0"], "--max-trials")
    assert not (tmp_path / "o").exists()
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine\n")
    _refused(capsys, [*cands, "--out", str(busy)], "holds other files (notes.txt)")
    assert [p.name for p in busy.iterdir()] == ["notes.txt"]
    _refused(capsys, [*cands, "--out", str(busy / "notes.txt")], "not a folder")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    text = json.dumps({"format": "evogait-trials", "format_version": 1,
                       "candidates": {"fingerprint": "0" * 64, "path": "elsewhere"}})  # fmt: skip
    (foreign / "trials.json").write_text(text)
    _refused(capsys, [*cands, "--out", str(foreign)], "another candidate set (elsewhere)")
    assert (foreign / "trials.json").read_text() == text
    # A log of this set, resumed with another fall speed: refused, kept.
    log = tmp_path / "log"
    log.mkdir()
    document = {
        "format": "evogait-trials", "format_version": 1,
        "candidates": {"fingerprint": _fingerprint(world)},
        "settings": {"fall_speed_m_s": 0.0, "choice": _choice()}, "trials": [],
    }  # fmt: skip
    (log / "trials.json").write_text(json.dumps(document))
    _refused(capsys, [*cands, "--out", str(log), "--fall-speed-m-s", "-0.05"], "fall_speed_m_s")
    assert json.loads((log / "trials.json").read_text()) == document


def _fingerprint(world: dict) -> str:
    from evogait.live.trials import fingerprint

    return fingerprint(read_candidates(world["folder"]))


def _choice() -> dict:
    from evogait.adapt.choose import ChoiceConfig

    return ChoiceConfig().to_dict()
