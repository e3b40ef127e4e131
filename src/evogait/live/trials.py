"""``evogait trials``: a few trials of an adaptation's candidates on the robot, each
chosen by Bayesian optimisation (``evogait.adapt.choose``), each answered by the
operator with the distance walked.

Every trial is ``play_gait`` with its whole safety gate (preflight, angle limits, slow
ramp to the gait's first pose, checked goals and speeds, health reads, torque off at
the end, on Ctrl-C/SIGTERM and on any error). Torque is off while the operator
measures. The log ``OUT/trials.json`` and the best walk so far ``OUT/chosen.json`` are
rewritten atomically after every answer, so a crash loses at most the trial in flight;
a rerun with the same OUT goes on after the last answered trial.

The answer is a distance in cm (negative: it walked backward) or ``f`` (it fell: the
trial counts ``fall_speed_m_s``, default 0 m/s, and its gait is never the chosen one).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from evogait.adapt.candidates import CandidateSet
from evogait.adapt.choose import Choice, ChoiceConfig, choose
from evogait.atomic import atomic_write_json, atomic_write_text
from evogait.errors import InputError
from evogait.gait.file import gait_to_dict
from evogait.live.bus import Bus
from evogait.live.errors import PlaybackInterruptedError
from evogait.live.play import play_gait, torque_off_note
from evogait.live.stop import StopOnSignal
from evogait.outputs import check_output
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError
from evogait.transfer.playback import DEFAULT_STEP_MS, GaitPlan, make_plan
from evogait.userfile import load_json, shown

FORMAT = "evogait-trials"
FORMAT_VERSION = 1
LOG = "trials.json"
CHOSEN = "chosen.json"
MAX_LOG_BYTES = 20_000_000
MAX_DISTANCE_CM = 10_000.0
ACCEPTED = (
    "accepted: the distance walked forward in cm, e.g. 42 or 42.5 (negative if it walked "
    "backward), or f if it fell; end of input (Ctrl-D) or Ctrl-C stops"
)
STOP_REASONS = ("reached", "max_trials", "all_tried", "operator", "interrupted", "error")
"""``stopped.reason`` of a log: the first four end with exit status 0, "interrupted" 130
(Ctrl-C, SIGTERM), "error" 2 (a servo error, a lost port, a failed write)."""


class TrialsError(InputError):
    """An OUT folder, a log or a setting the trials cannot use (one line, exit 2)."""


@dataclass(frozen=True)
class TrialSettings:
    """How the trials run (the command's flags)."""

    max_trials: int = 10
    """Most trials in all, those of a resumed log included."""
    seconds: float = 10.0
    """Wanted play time of each trial, s (whole gait cycles: the nearest count, >= 1)."""
    fall_speed_m_s: float = 0.0
    """Speed a fall counts as in the model, m/s."""
    speed: int | None = None
    """AX-12 moving speed of the gait rows (None: the calibration's speed cap)."""
    step_ms: float = DEFAULT_STEP_MS
    """Time between two sent poses, ms."""
    clamp: bool = False
    """Clip targets into the limits instead of refusing a candidate."""
    choice: ChoiceConfig = field(default_factory=ChoiceConfig)
    """The model and the stop rule."""

    def __post_init__(self) -> None:
        if isinstance(self.max_trials, bool) or not 1 <= self.max_trials <= 1000:
            raise TrialsError(f"`max_trials` must be 1..1000, got {self.max_trials}")
        if not (math.isfinite(self.seconds) and 0 < self.seconds <= 600):
            raise TrialsError(f"`seconds` must be in (0, 600], got {self.seconds}")
        if not (math.isfinite(self.fall_speed_m_s) and abs(self.fall_speed_m_s) <= 1.0):
            raise TrialsError(f"`fall_speed_m_s` must be in -1..1 m/s, got {self.fall_speed_m_s}")


@dataclass(frozen=True)
class Answer:
    """What the operator said of one trial."""

    text: str
    distance_cm: float | None
    fell: bool


def parse_answer(text: str) -> Answer | None:
    """The operator's line: a distance in cm or ``f`` (fell); None for anything else."""
    word = text.strip()
    if word.lower() in ("f", "fell"):
        return Answer(word, None, True)
    try:
        value = float(word)
    except ValueError:
        return None
    if not math.isfinite(value) or abs(value) > MAX_DISTANCE_CM:
        return None
    return Answer(word, value, False)


def cycles_for(plan: GaitPlan, seconds: float) -> tuple[int, float]:
    """Whole cycles nearest to ``seconds`` (at least one) and the seconds they take."""
    period_s = float(plan.delays_ms.sum()) / 1000.0
    cycles = max(1, round(seconds / period_s))
    return cycles, cycles * period_s


def trial_plans(
    candidates: CandidateSet, calibration: Calibration, settings: TrialSettings
) -> list[GaitPlan]:
    """Every candidate's checked plan, before the bus is opened; an error names it."""
    plans = []
    for c in candidates.candidates:
        try:
            plans.append(
                make_plan(c.gait, calibration, settings.speed, settings.step_ms, settings.clamp)
            )
        except HardwareError as error:
            raise type(error)(f"candidate {c.name}: {error}") from None
    return plans


def fingerprint(candidates: CandidateSet) -> str:
    """sha256 of what the trials depend on: names, gaits, sim speeds, descriptors."""
    data = [
        [c.name, gait_to_dict(c.gait), c.sim_speed_m_s, list(c.descriptor)]
        for c in candidates.candidates
    ]
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _model(choice: Choice) -> dict[str, list[float]]:
    return {
        "mean_m_s": [round(float(v), 6) for v in choice.mean_m_s],
        "sd_m_s": [round(float(v), 6) for v in choice.sd_m_s],
    }


class TrialsLog:
    """OUT/trials.json in memory: the set's fingerprint, the settings, the trials, why
    they stopped; ``open_log`` makes one, ``write`` puts it (and chosen.json) on disk."""

    def __init__(
        self,
        out_dir: Path,
        candidates: CandidateSet,
        settings: TrialSettings,
        made_by: dict[str, Any],
        trials: list[dict[str, Any]],
    ) -> None:
        self.out_dir, self.candidates, self.settings = out_dir, candidates, settings
        self.made_by = made_by
        self.trials = trials
        self.stopped: dict[str, Any] | None = None

    @property
    def tried(self) -> dict[int, float]:
        """Candidate index -> the speed the model was given, m/s."""
        return {t["candidate"]: t["speed_m_s"] for t in self.trials}

    @property
    def best(self) -> dict[str, Any] | None:
        """The trial of the highest measured speed that did not fall (the first of a tie)."""
        walked = [t for t in self.trials if not t["fell"]]
        return max(walked, key=lambda t: t["speed_m_s"]) if walked else None

    def document(self) -> dict[str, Any]:
        cs, s = self.candidates, self.settings
        best = self.best
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "candidates": {
                "path": cs.source,
                "robot": cs.robot,
                "fingerprint": fingerprint(cs),
                "names": [c.name for c in cs.candidates],
                "sim_speed_m_s": [c.sim_speed_m_s for c in cs.candidates],
            },
            "settings": {
                "max_trials": s.max_trials,
                "seconds": s.seconds,
                "fall_speed_m_s": s.fall_speed_m_s,
                "speed": s.speed,
                "step_ms": s.step_ms,
                "clamp": s.clamp,
                "choice": s.choice.to_dict(),
            },
            "made_by": self.made_by,
            "trials": self.trials,
            "best": None
            if best is None
            else {k: best[k] for k in ("trial", "candidate", "name", "speed_m_s")},
            "stopped": self.stopped,
        }

    def write(self) -> None:
        """trials.json, then chosen.json (the best walk so far), each atomically."""
        self.out_dir.mkdir(exist_ok=True)
        atomic_write_json(self.out_dir / LOG, self.document())
        best = self.best
        if best is None:
            return
        c = self.candidates.candidates[best["candidate"]]
        meta = {
            "made_by": {
                **self.made_by,
                "trials": str(self.out_dir / LOG),
                "candidates": self.candidates.source,
                "candidate": c.name,
                "adapted_by": self.candidates.made_by,
            },
            "trials": {
                "trial": best["trial"],
                "num_trials": len(self.trials),
                "measured_speed_m_s": best["speed_m_s"],
                "distance_cm": best["distance_cm"],
                "seconds": best["seconds"],
                "sim_speed_m_s": c.sim_speed_m_s,
            },
        }
        text = json.dumps(gait_to_dict(c.gait, name=c.name, meta=meta), indent=1) + "\n"
        atomic_write_text(self.out_dir / CHOSEN, text)


def _check_logged(doc: Any, where: str, candidates: CandidateSet, settings: TrialSettings):
    """The trials of a log made for this set with these choice settings, else refuse."""
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise TrialsError(f"{where} is not a trials log of evogait; give another --out")
    if doc.get("format_version") != FORMAT_VERSION:
        raise TrialsError(f"{where}: format_version must be {FORMAT_VERSION}")
    logged = doc.get("candidates") if isinstance(doc.get("candidates"), dict) else {}
    if logged.get("fingerprint") != fingerprint(candidates):
        raise TrialsError(
            f"{where} holds trials of another candidate set ({logged.get('path')!s:.80}); "
            "give another --out"
        )
    old = doc.get("settings") if isinstance(doc.get("settings"), dict) else {}
    now = {"fall_speed_m_s": settings.fall_speed_m_s, "choice": settings.choice.to_dict()}
    for key, value in now.items():
        if old.get(key) != value:
            raise TrialsError(
                f"{where} was run with {key} {old.get(key)!s:.80}, not {value}; "
                "rerun with the same settings or give another --out"
            )
    trials = doc.get("trials")
    if not isinstance(trials, list):
        raise TrialsError(f"{where}: trials must be a list")
    seen: set[int] = set()
    n = len(candidates.candidates)
    for k, t in enumerate(trials):
        ok = isinstance(t, dict) and isinstance(t.get("candidate"), int)
        ok = ok and 0 <= t["candidate"] < n and t["candidate"] not in seen
        ok = ok and t.get("name") == candidates.candidates[t["candidate"]].name
        speed = t.get("speed_m_s") if ok else None
        ok = ok and isinstance(speed, int | float) and math.isfinite(speed)
        ok = ok and isinstance(t.get("fell"), bool) and t.get("trial") == k + 1
        if not ok:
            raise TrialsError(
                f"{where}: trials[{k}] is not a trial of this set; give another --out"
            )
        seen.add(t["candidate"])
    return trials


def open_log(
    out_dir: str | Path,
    candidates: CandidateSet,
    settings: TrialSettings,
    made_by: dict[str, Any],
    inputs: Sequence[str | Path] = (),
) -> TrialsLog:
    """The log of OUT: a new one, or the trials already answered there (resume).

    Writes nothing. Refuses (TrialsError or OutputError, one line) an OUT that is a
    file, lies in a run directory, holds other files than a trials log and its chosen
    gait, or holds a log of another candidate set or other choice settings.
    """
    out = check_output(out_dir, folder=True, inputs=inputs)
    trials: list[dict[str, Any]] = []
    if out.is_dir():
        names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
        others = [n for n in names if n not in (LOG, CHOSEN)]
        if others or (names and LOG not in names):
            shown_names = ", ".join(others or names)
            raise TrialsError(
                f"{shown(out)} holds other files ({shown_names:.120}), not trials; "
                "give a new or empty folder as --out"
            )
        if LOG in names:
            where = shown(out / LOG)
            doc = load_json(out / LOG, "trials log", MAX_LOG_BYTES, TrialsError)
            trials = _check_logged(doc, where, candidates, settings)
    elif not out.parent.is_dir():
        raise TrialsError(f"{shown(out)}: folder {shown(out.parent)} does not exist")
    return TrialsLog(out, candidates, settings, made_by, trials)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While the operator is asked (torque off): SIGTERM ends the wait as Ctrl-C does."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _ask(name: str, ask_fn: Callable[[str], str | None], log: Callable[[str], None]):
    """The operator's answer of trial ``name``; None at the end of input."""
    prompt = (
        f"{name}: distance walked forward in cm (f = it fell); measure, put the robot "
        "back on the start line, then answer: "
    )
    with _sigterm_as_interrupt():
        while True:
            try:
                line = ask_fn(prompt)
            except EOFError:
                return None
            if line is None:
                return None
            answer = parse_answer(line)
            if answer is not None:
                return answer
            log(ACCEPTED)


def _cm_s(value: float) -> str:
    return f"{100.0 * value:.1f} cm/s"


def _finish(
    log: TrialsLog,
    choice: Choice,
    say: Callable[[str], None],
    stop: tuple[str, str] | None = None,
) -> TrialsLog:
    """Set why the trials stopped, write the log, say it."""
    s, names = log.settings, [c.name for c in log.candidates.candidates]
    if stop is not None:
        reason, message = stop
    elif choice.reason == "reached" and choice.best is not None:
        reason = "reached"
        measured = log.tried[choice.best]
        message = (
            f"{names[choice.best]} measured {_cm_s(measured)}, at least {s.choice.alpha:g} x "
            f"the highest predicted mean {_cm_s(float(np.max(choice.mean_m_s)))}"
        )
    elif choice.reason == "all_tried":
        reason, message = "all_tried", "every candidate was tried"
    else:
        reason, message = "max_trials", f"{len(log.trials)} trials, max_trials = {s.max_trials}"
    log.stopped = {"reason": reason, "message": message, "after_trials": len(log.trials)}
    log.write()
    say(f"stopped: {message}")
    return log


def finish_if_done(log: TrialsLog, log_fn: Callable[[str], None] | None = None) -> bool:
    """With nothing left to try (the stop rule, every candidate, ``max_trials``): set
    why, write the log and return True, without the robot; else False, writing nothing."""
    cs, s = log.candidates, log.settings
    prior = [c.sim_speed_m_s for c in cs.candidates]
    choice = choose(prior, [c.descriptor for c in cs.candidates], log.tried, s.choice)
    if choice.index is not None and len(log.trials) < s.max_trials:
        return False
    _finish(log, choice, log_fn or (lambda line: None))
    return True


def run_trials(
    bus: Bus,
    log: TrialsLog,
    plans: Sequence[GaitPlan],
    ask_fn: Callable[[str], str | None],
    log_fn: Callable[[str], None] | None = None,
) -> TrialsLog:
    """Play, ask, update the model, choose, until the stop rule, ``max_trials`` trials,
    every candidate tried, or the end of the operator's input.

    Args:
      bus: an open Bus of the candidates' robot.
      log: from ``open_log`` (a resumed one goes on after its last trial).
      plans: ``trial_plans`` of the log's candidates, in their order.
      ask_fn: shows a prompt and returns the operator's line; None (or EOFError) at the
        end of input; a KeyboardInterrupt it raises stops as Ctrl-C.
      log_fn: receives one line per step.

    Returns:
      The log, with ``stopped`` set and written. Raises PlaybackInterruptedError (Ctrl-C,
      SIGTERM) or a HardwareError (servo error, lost port) after writing the log with
      the reason; torque is off on every path.
    """
    say = log_fn or (lambda line: None)
    cs, s = log.candidates, log.settings
    prior = [c.sim_speed_m_s for c in cs.candidates]
    desc = [c.descriptor for c in cs.candidates]
    tried = log.tried
    choice = choose(prior, desc, tried, s.choice)
    log.stopped = None
    log.write()  # the settings and the trials so far, before the robot moves
    if tried:
        say(f"resuming after {len(tried)} answered trial(s) in {shown(log.out_dir / LOG)}")
    in_play = False
    try:
        while True:
            if choice.index is None or len(log.trials) >= s.max_trials:
                return _finish(log, choice, say)
            i = choice.index
            c, plan = cs.candidates[i], plans[i]
            cycles, played_s = cycles_for(plan, s.seconds)
            k = len(log.trials) + 1
            say(
                f"trial {k}/{s.max_trials}: {c.name} (simulated {_cm_s(c.sim_speed_m_s)}, "
                f"predicted {_cm_s(choice.mean_m_s[i])} +- {_cm_s(choice.sd_m_s[i])}); "
                f"{cycles} cycle(s), {played_s:.1f} s"
            )
            in_play = True
            with StopOnSignal() as stop:
                play_gait(bus, plan, cycles=cycles, stop=stop, log_fn=say)
            in_play = False
            answer = _ask(c.name, ask_fn, say)
            if answer is None:
                return _finish(log, choice, say, ("operator", "end of the operator's input"))
            speed = s.fall_speed_m_s if answer.fell else answer.distance_cm / 100.0 / played_s
            tried[i] = speed
            before = choice
            choice = choose(prior, desc, tried, s.choice)
            log.trials.append(
                {
                    "trial": k,
                    "candidate": i,
                    "name": c.name,
                    "sim_speed_m_s": c.sim_speed_m_s,
                    "cycles": cycles,
                    "seconds": round(played_s, 3),
                    "answer": answer.text,
                    "distance_cm": answer.distance_cm,
                    "fell": answer.fell,
                    "speed_m_s": speed,
                    "ucb_m_s": round(float(before.ucb_m_s[i]), 6),
                    "chosen_by": "upper confidence bound" if k > 1 else "highest prior",
                    "before": _model(before),
                    "after": _model(choice),
                    "time": datetime.now(UTC).isoformat(timespec="seconds"),
                }
            )
            log.write()
            best = log.best
            say(
                f"{c.name}: {'fell' if answer.fell else _cm_s(speed)}; best so far "
                + (f"{best['name']} {_cm_s(best['speed_m_s'])}" if best else "none")
                + f"; highest predicted mean {_cm_s(float(np.max(choice.mean_m_s)))}"
            )
    except BaseException as error:
        interrupted = isinstance(error, KeyboardInterrupt | PlaybackInterruptedError)
        reason = "interrupted" if interrupted else "error"
        note = "" if in_play else torque_off_note(bus)  # play_gait switched it off itself
        message = str(error) or type(error).__name__
        if isinstance(error, KeyboardInterrupt):
            message = "interrupted at the question: no trial in flight"
        log.stopped = {"reason": reason, "message": message + note, "after_trials": len(log.trials)}
        with contextlib.suppress(OSError):
            log.write()
        if isinstance(error, KeyboardInterrupt):
            raise PlaybackInterruptedError(message + note) from None
        raise
