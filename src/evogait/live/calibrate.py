"""``evogait calibrate``: the servo test of every joint in turn, the robot hung on a stand.

For each joint, every other servo holding the ready pose (through the calibration), the
joint plays the rows of ``evogait.servotest`` (steps, small steps and a chirp at each
compliance slope) and only that servo is read back, so the sample rate is high. Each
joint's test is a ``GaitPlan`` played by ``play_gait`` with a ``Recorder`` observing,
the gate of ``evogait play``/``record --test step``: pings, angle-limit registers, the
slow ramp, every goal and speed checked (``transfer.playback``), the speed cap, the
health check, torque off on Ctrl-C/SIGTERM, on any servo error and on a lost port.

Torque stays on between two joints (the robot hangs on a stand: the next joint starts
from the ready pose it holds, with no limp drop and no long ramp); it goes off after the
last joint, and on every error or interrupt, whichever joint it hits, and the message
says so.

The output folder holds ``calibrate.json`` (the manifest: format "evogait-calibrate",
robot, joints, slopes, moving speed, the calibration's content and file name, the
evogait version, the joints done) and one recording per joint, ``servo_<ID:02d>.json``
(``evogait.recording``, kind "step", only the tested servo sampled), each written
atomically once that joint's test finished. Rerun on the same folder, joints whose file
is a finished test of that joint at the same slopes are skipped: a run stopped during a
joint goes on from that joint. A partial or foreign file is refused, never overwritten;
a folder holding anything else is refused unless it is a calibrate folder.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evogait import __version__
from evogait.atomic import atomic_write_json
from evogait.errors import EvogaitError, InputError
from evogait.live.bus import Bus
from evogait.live.errors import PlaybackInterruptedError
from evogait.live.play import play_gait, torque_off_note
from evogait.live.recorder import Recorder
from evogait.live.registers import COMPLIANCE_SLOPES
from evogait.outputs import OutputError, check_output
from evogait.recording import Recording, RecordingError, load_recording, save_recording
from evogait.robot.spec import RobotSpec
from evogait.servotest import servo_test
from evogait.transfer.calibration import Calibration
from evogait.transfer.errors import HardwareError, LimitError
from evogait.transfer.playback import GaitPlan, check_plan
from evogait.userfile import load_json, shown

MANIFEST = "calibrate.json"
FORMAT = "evogait-calibrate"
FORMAT_VERSION = 1
MAX_MANIFEST_BYTES = 1 << 20
JOINT_FILE = re.compile(r"servo_[0-9]{2,3}\.json")
OVERHEAD_S = 1.0
"""Per joint, besides its rows: pings, limit registers, the ramp, the 0.5 s settle, the
save (for the time left shown)."""
PROGRESS_EVERY_S = 0.5
"""Progress within a joint is reported at most this often."""


class CalibrateDirError(OutputError):
    """An output folder calibrate may not use, or a file in it that it may not skip."""


def _name(spec: RobotSpec, joint: int) -> str:
    return spec.joint_names[int(spec.index([joint])[0])]


def joint_file(servo_id: int) -> str:
    """The recording's file name of one servo: ``servo_13.json``."""
    return f"servo_{servo_id:02d}.json"


def parse_joints(text: str, robot: RobotSpec) -> tuple[int, ...]:
    """The servo IDs of ``1-18``, ``9,11,13`` or ``9-12,15``, in the order given.

    Raises InputError (one line) for a malformed list, an unknown or repeated ID.
    """
    ids: list[int] = []
    for part in str(text).split(","):
        match = re.fullmatch(r"\s*([0-9]{1,3})\s*(?:-\s*([0-9]{1,3})\s*)?", part)
        if match is None:
            raise InputError(
                f"`joints` must be servo IDs like 1-18 or 9,11,13, got {shown(text)!r:.60}"
            )
        first, last = int(match[1]), int(match[2] or match[1])
        if last < first:
            raise InputError(f"`joints`: range {first}-{last} runs backwards")
        ids += range(first, last + 1)
    unknown = [i for i in ids if i not in robot.servo_ids]
    if unknown:
        raise InputError(f"`joints`: {unknown[0]} is not a servo of {robot.name} ({robot.id_text})")
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise InputError(f"`joints`: servo {repeated[0]} is named twice")
    return tuple(ids)


def check_slopes(slopes: Iterable[int]) -> tuple[int, ...]:
    """Compliance slopes to test, in order: each one the AX-12 tells apart, no repeats."""
    out = tuple(slopes)
    allowed = ", ".join(map(str, COMPLIANCE_SLOPES))
    if not out:
        raise InputError(f"`slopes`: name at least one compliance slope ({allowed})")
    for slope in out:
        if isinstance(slope, bool) or slope not in COMPLIANCE_SLOPES:
            raise InputError(f"`slopes`: {slope!r:.20} is not an AX-12 slope ({allowed})")
    if len(set(out)) != len(out):
        raise InputError("`slopes`: each slope once")
    return out


def servo_test_plan(
    calibration: Calibration, joint: int, slopes: Iterable[int]
) -> tuple[GaitPlan, list[int]]:
    """One joint's servo test as a plan, the way ``recorder.step_test_plan`` builds the
    step test: every servo at the ready pose through ``calibration``; row r = that pose
    plus ``servotest`` offset r on the joint's column, held until the next row's time;
    moving speed = the speed cap.

    Returns:
      (plan, compliance slope per row). Raises LimitError (one line) if the test leaves
      the calibration's limits, before anything is sent.
    """
    spec = calibration.spec
    if joint not in spec.servo_ids:
        raise LimitError(f"servo {joint} is not a servo of {spec.name} ({spec.id_text})")
    test = servo_test(tuple(slopes))
    ready_rad = Calibration(robot=spec.name).to_rad(np.asarray(spec.ready_pose_ticks, float))
    base = np.floor(calibration.to_ticks(ready_rad) + 0.5).astype(int)
    (col,) = spec.index([joint])
    lower, upper = calibration.limits_of(joint)
    low, high = base[col] + test.offsets.min(), base[col] + test.offsets.max()
    if not (lower <= low and high <= upper):
        raise LimitError(
            f"{spec.joint_names[col]} (servo {joint}): its servo test reaches {low}..{high} "
            f"(ready pose {base[col]} +- {test.reach_ticks}), outside the calibration's "
            f"limits {lower}..{upper} ({calibration.source}); nothing was sent"
        )
    ticks = np.tile(base, (len(test.offsets), 1))
    ticks[:, col] += test.offsets
    ends = np.append(test.times_s, test.duration_s)
    delays = np.round(np.diff(ends) * 1000.0).astype(int)  # whole ms: 300, 350, 24
    plan = GaitPlan(
        ticks=ticks,
        delays_ms=delays,
        times_s=test.times_s,
        speed=calibration.speed_cap,
        calibration=calibration,
        period_s=float(delays.sum()) / 1000.0,
    )
    check_plan(plan)
    return plan, [int(s) for s in test.slopes]


@dataclass(frozen=True)
class CalibrateJob:
    """What one ``calibrate`` run does: checked by ``prepare``, played by ``run_calibration``."""

    out: Path
    calibration: Calibration
    calibration_file: str | None
    joints: tuple[int, ...]
    """The joints asked for, in the order tested."""
    slopes: tuple[int, ...]
    plans: Mapping[int, tuple[GaitPlan, list[int]]]
    done: tuple[int, ...]
    """The joints whose finished recording is in ``out`` already (skipped)."""
    listed: tuple[int, ...]
    """Every joint asked for in ``out`` so far (this run's and the manifest's)."""
    settings: Mapping[str, Any] = field(default_factory=dict)
    """Stored in each recording (port, baud, latency)."""

    @property
    def todo(self) -> tuple[int, ...]:
        """The joints still to test, in order."""
        return tuple(j for j in self.joints if j not in self.done)

    @property
    def joint_s(self) -> float:
        """About how long one joint takes, s."""
        return float(next(iter(self.plans.values()))[0].period_s) + OVERHEAD_S


def prepare(
    out: str | Path,
    calibration: Calibration,
    joints: Iterable[int],
    slopes: Iterable[int],
    calibration_file: str | None = None,
    settings: Mapping[str, Any] | None = None,
) -> CalibrateJob:
    """Check everything before the port opens: slopes, each joint's test against the
    limits, the output folder and the files in it. Writes nothing.

    Raises LimitError, CalibrateDirError or OutputError (one line).
    """
    slopes = check_slopes(slopes)
    joints = tuple(joints)
    if not joints:
        raise InputError("`joints`: name at least one servo")
    plans = {j: servo_test_plan(calibration, j, slopes) for j in joints}
    path = check_output(out, folder=True, inputs=[calibration_file] if calibration_file else [])
    manifest = _read_folder(path, calibration, slopes)
    listed = tuple(manifest.get("joints", ())) if manifest else ()
    listed += tuple(j for j in joints if j not in listed)
    done = []
    for joint in joints:
        file = path / joint_file(joint)
        if file.exists() or file.is_symlink():
            _check_joint_file(file, joint, plans[joint][0], slopes)
            done.append(joint)
    return CalibrateJob(
        out=path,
        calibration=calibration,
        calibration_file=calibration_file,
        joints=joints,
        slopes=slopes,
        plans=plans,
        done=tuple(done),
        listed=listed,
        settings=dict(settings or {}),
    )


def _is_temp(p: Path) -> bool:
    """A temp file left by an atomic write that was killed (``.<name>.<random>.tmp``)."""
    return p.name.startswith(".") and p.name.endswith(".tmp") and p.is_file()


def _read_folder(path: Path, calibration: Calibration, slopes: tuple[int, ...]) -> dict | None:
    """The manifest of an existing calibrate folder (None: no folder, or an empty one);
    CalibrateDirError for a folder that holds anything else or another robot's,
    slopes' or calibration's measurements."""
    if not path.exists():
        return None
    names = sorted(p.name for p in path.iterdir() if not _is_temp(p))
    if not names:
        return None
    if MANIFEST not in names:
        raise CalibrateDirError(
            f"{shown(path)} is not empty and holds no {MANIFEST}: it is no calibrate folder; "
            "give a new or empty folder as `out`"
        )
    foreign = [n for n in names if n != MANIFEST and not JOINT_FILE.fullmatch(n)]
    if foreign:
        raise CalibrateDirError(
            f"{shown(path)} holds {shown(foreign[0])}, which calibrate does not write; "
            "move it away or give another folder as `out`"
        )
    doc = load_json(path / MANIFEST, "calibrate manifest", MAX_MANIFEST_BYTES, CalibrateDirError)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CalibrateDirError(
            f"{shown(path / MANIFEST)} is not an {FORMAT} manifest; give another folder as `out`"
        )
    spec, again = calibration.spec, "to go on, or give another folder as `out`"
    if doc.get("robot") != spec.name:
        raise CalibrateDirError(
            f"{shown(path)} holds measurements of robot {_text(doc.get('robot'))}, not "
            f"{spec.name}; give another folder as `out`"
        )
    if doc.get("slopes") != list(slopes):
        raise CalibrateDirError(
            f"{shown(path)} was measured at slopes {_text(doc.get('slopes'))}, not "
            f"{_text(slopes)}; pass the same `slopes` {again}"
        )
    if doc.get("calibration") != calibration.to_dict():
        was = _text(doc.get("calibration_file") or "defaults")
        raise CalibrateDirError(
            f"{shown(path)} was measured with another calibration ({was}); pass the same "
            f"calibration {again}"
        )
    joints = doc.get("joints")
    if not isinstance(joints, list) or not all(j in spec.servo_ids for j in joints):
        raise CalibrateDirError(
            f"{shown(path / MANIFEST)}: joints must be servo IDs of {spec.name}"
        )
    return doc


def _text(values: Any) -> str:
    """A value of a file for a message: a list as 16,32,64, cut and quoted as needed."""
    if isinstance(values, list | tuple):
        return ",".join(shown(str(v)) for v in values[:10])
    return shown(str(values))


def _check_joint_file(path: Path, joint: int, plan: GaitPlan, slopes: tuple[int, ...]) -> None:
    """Refuse (one line) a file that is not the finished servo test of ``joint``."""
    hint = f"move it away to measure servo {joint} again (nothing was overwritten)"
    try:
        rec = load_recording(path)
    except RecordingError as error:
        raise CalibrateDirError(f"{error}: not a finished servo test; {hint}") from None
    settings, where = rec.settings, shown(path)
    if rec.kind != "step" or settings.get("test") != "servo":
        raise CalibrateDirError(f"{where} is not a servo test recording; {hint}")
    if settings.get("servo_id") != joint or rec.sampled_ids != (joint,):
        raise CalibrateDirError(
            f"{where} is a recording of servo(s) {_text(rec.sampled_ids)}, not {joint}; {hint}"
        )
    if settings.get("slopes") != list(slopes):
        raise CalibrateDirError(
            f"{where} was measured at slopes {_text(settings.get('slopes'))}, not "
            f"{_text(slopes)}; {hint}"
        )
    if rec.goal_ticks.shape[0] != plan.num_steps:
        raise CalibrateDirError(
            f"{where} holds {rec.goal_ticks.shape[0]} of the test's {plan.num_steps} goal "
            f"rows: a partial recording; {hint}"
        )
    if rec.servo_ids != plan.robot.servo_ids or not np.array_equal(rec.goal_ticks, plan.ticks):
        raise CalibrateDirError(
            f"{where} holds other goal rows than this calibration's servo test; {hint}"
        )


@dataclass(frozen=True)
class CalibrateProgress:
    """One progress event: joint ``index`` of ``num_joints``."""

    index: int
    """1-based place of the joint in the joints asked for."""
    num_joints: int
    servo_id: int
    name: str
    state: str
    """"skipped" (recorded before), "testing" (at its start and every PROGRESS_EVERY_S),
    "done"."""
    fraction: float
    """How much of this joint's test is done, 0..1."""
    seconds_left: float
    """About how long until the last joint is done."""
    samples: int = 0
    """Samples recorded ("done")."""


@dataclass
class CalibrateReport:
    """What ``run_calibration`` did."""

    recorded: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    samples: dict[int, int] = field(default_factory=dict)
    torque_off: bool = False


@dataclass
class _TestRecorder(Recorder):
    """The Recorder, telling ``row_fn`` of every goal row sent."""

    row_fn: Callable[[int], None] | None = None

    def sent(self, row: int, ticks: np.ndarray, t: float) -> None:
        super().sent(row, ticks, t)
        if self.row_fn is not None:
            self.row_fn(row)


def _write_manifest(job: CalibrateJob, done: list[int]) -> None:
    spec = job.calibration.spec
    atomic_write_json(
        job.out / MANIFEST,
        {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "robot": spec.name,
            "joints": list(job.listed),
            "joint_names": {str(j): _name(spec, j) for j in job.listed},
            "slopes": list(job.slopes),
            "moving_speed": job.calibration.speed_cap,
            "calibration": job.calibration.to_dict(),
            "calibration_file": job.calibration_file,
            "evogait_version": __version__,
            "done": sorted(done),
            "files": {str(j): joint_file(j) for j in sorted(done)},
        },
    )


def run_calibration(
    bus: Bus,
    job: CalibrateJob,
    stop: threading.Event | None = None,
    log_fn: Callable[[str], None] | None = None,
    progress_fn: Callable[[CalibrateProgress], None] | None = None,
) -> CalibrateReport:
    """Test every joint of ``job.todo`` in turn and write its recording (module docstring).

    Args:
      bus: the open bus of the calibration's robot.
      job: from ``prepare``.
      stop: set it (Ctrl-C, SIGTERM) to stop; torque goes off and
        PlaybackInterruptedError is raised.
      log_fn: receives playback's lines.
      progress_fn: receives a CalibrateProgress per joint skipped, started, done, and
        within a joint every PROGRESS_EVERY_S.

    Returns:
      A CalibrateReport. Raises HardwareError subclasses (one line, naming the joint,
      saying whether torque is off and how to go on) after switching torque off.
    """
    stop = stop or threading.Event()
    log = log_fn or (lambda line: None)
    show = progress_fn or (lambda event: None)
    spec, n = job.calibration.spec, len(job.joints)
    todo = job.todo
    report = CalibrateReport(skipped=list(job.done))

    def event(joint: int, state: str, fraction: float, samples: int = 0) -> CalibrateProgress:
        left = todo[todo.index(joint) :] if joint in todo else todo
        seconds = max(0.0, (len(left) - fraction) * job.joint_s) if left else 0.0
        index = job.joints.index(joint) + 1
        return CalibrateProgress(index, n, joint, _name(spec, joint), state, fraction, seconds,
                                 samples)  # fmt: skip

    for joint in job.done:
        show(event(joint, "skipped", 1.0))
    if not todo:
        report.torque_off = True  # nothing moved
        return report
    if bus.robot is not spec:
        raise HardwareError(
            f"the calibration is for robot {spec.name}, the bus on {bus.port_name} for "
            f"{bus.robot.name}; nothing was sent"
        )
    job.out.mkdir(exist_ok=True)
    done = list(job.done)
    _write_manifest(job, done)
    torque = "untouched"  # then "held" (on, between joints) or "off"
    joint, recorder = todo[0], None
    try:
        for joint in todo:
            if stop.is_set():
                raise PlaybackInterruptedError("interrupted before its test")
            last = joint == todo[-1]
            recorder = _recorder(bus, job, joint, lambda f, j=joint: show(event(j, "testing", f)))
            show(event(joint, "testing", 0.0))
            torque = "in play"  # play_gait switches it off on any error, and says so
            play_gait(bus, job.plans[joint][0], hold=not last, stop=stop, log_fn=log,
                      observer=recorder)  # fmt: skip
            torque = "off" if last else "held"
            recorder.restore_slope()
            rec = _save(job, joint, recorder)
            done.append(joint)
            _write_manifest(job, done)
            report.recorded.append(joint)
            report.samples[joint] = int(rec.sample_t_s.shape[0])
            show(event(joint, "done", 1.0, report.samples[joint]))
    except BaseException as error:
        note = _torque_note(bus, torque)
        if torque == "in play" and recorder is not None:  # as record(): slope back to 32
            try:
                recorder.restore_slope()
            except HardwareError as restore_error:
                note += f"; compliance slope not restored: {restore_error}"
        failure = _failed(error, job, joint, done, note)
        if failure is None:
            raise
        raise failure from None
    report.torque_off = True
    return report


def _recorder(
    bus: Bus, job: CalibrateJob, joint: int, fraction_fn: Callable[[float], None]
) -> _TestRecorder:
    """The joint's Recorder: only that servo read, its slope set per row."""
    plan, row_slopes = job.plans[joint]
    end = np.cumsum(plan.delays_ms) / float(plan.delays_ms.sum())
    last = [time.monotonic()]

    def row(r: int) -> None:
        now = time.monotonic()
        if r and now - last[0] >= PROGRESS_EVERY_S:
            last[0] = now
            fraction_fn(float(end[r - 1]))

    return _TestRecorder(bus, (joint,), row_slopes, joint, row_fn=row)


def _save(job: CalibrateJob, joint: int, recorder: Recorder) -> Recording:
    """The joint's recording, written atomically; HardwareError if there is none or it
    cannot be written, CalibrateDirError if a file appeared under its name meanwhile."""
    plan = job.plans[joint][0]
    spec = job.calibration.spec
    settings: dict[str, Any] = {
        **job.settings,
        "test": "servo",
        "servo_id": joint,
        "joint": _name(spec, joint),
        "slopes": list(job.slopes),
        "moving_speed": plan.speed,
        "evogait_version": __version__,
    }
    rec = recorder.recording(plan, "step", None, settings)
    if rec is None:
        raise HardwareError(
            f"no sample of servo {joint} fitted between its {len(recorder.goal_t)} goal rows: "
            "nothing recorded (a slow bus? set the adapter's latency timer to 1 ms)"
        )
    settings["sample_rate_hz"] = round(rec.sample_rate_hz, 2)
    rec = recorder.recording(plan, "step", None, settings)
    assert rec is not None
    path = job.out / joint_file(joint)
    if path.exists() or path.is_symlink():
        raise CalibrateDirError(f"{shown(path)} appeared during the test; it was not overwritten")
    try:
        save_recording(rec, path)
    except OSError as error:
        raise HardwareError(
            f"{shown(path)}: cannot write the recording: {error.strerror or error}"
        ) from None
    return rec


def _torque_note(bus: Bus, torque: str) -> str:
    """How torque stands after an error, switching it off where it was held."""
    if torque == "held":
        return torque_off_note(bus)
    if torque == "off":
        return "; torque is off on all servos"
    if torque == "untouched":
        return "; the robot did not move"
    return ""  # in play: play_gait switched it off, and its message says so


def _failed(
    error: BaseException, job: CalibrateJob, joint: int, done: list[int], note: str
) -> EvogaitError | None:
    """The one-line error of a run stopped at ``joint``; None: re-raise ``error`` as is."""
    name = _name(job.calibration.spec, joint)
    where = f"joint {job.joints.index(joint) + 1} of {len(job.joints)} (servo {joint}, {name})"
    resume = (
        f"{len(done)} of {len(job.joints)} joints recorded in {shown(job.out)}; rerun the same "
        f"command to go on from servo {joint}"
    )
    if isinstance(error, KeyboardInterrupt):
        return PlaybackInterruptedError(f"{where}: interrupted{note}; {resume}")
    if isinstance(error, OSError):
        why = error.strerror or str(error)
        return HardwareError(f"{where}: cannot write to {shown(job.out)}: {why}{note}; {resume}")
    if isinstance(error, EvogaitError):
        kind = type(error) if isinstance(error, HardwareError | OutputError) else HardwareError
        return kind(f"{where}: {error}{note}; {resume}")
    return None
