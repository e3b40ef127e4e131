"""Synthetic recordings: what a robot with known parameters would have recorded.

The ground truth of the identification tests and ``benchmarks/identification.py``:
the goal rows a controller sends (whole ticks), played by the simulator with the true
parameters through the same replay as ``identify`` uses, then read like a bus reads
servos: a full sample every 1 / ``rate_hz`` s, the servos one after another
``READ_GAP_S`` apart, rounded to whole ticks after a uniform measurement noise of
+-``noise_ticks``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from evogait import units
from evogait.identify.replay import segments, simulate_segment
from evogait.recording import Recording
from evogait.robot import get_robot, pose
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator

READ_GAP_S = 0.0005
"""Time between two servos' reads within a full sample (a 1 Mbps read round trip)."""


def _sample_times(duration_s: float, k: int, rate_hz: float) -> np.ndarray:
    rows = np.arange(0.0, duration_s, 1.0 / rate_hz) + 0.002
    return rows[:, None] + READ_GAP_S * np.arange(k)[None, :]


def _observe(
    rng: np.random.Generator,
    rec: Recording,
    truth: RobotParams,
    noise_ticks: float,
    sim: Simulator,
) -> Recording:
    """``rec`` with its positions replaced by what ``truth`` gives, read with noise."""
    spec = get_robot(rec.robot)
    ids = np.array(rec.sampled_ids)
    q = np.concatenate([simulate_segment(sim, seg, truth) for seg in segments(rec)])
    ticks = units.rad_to_ticks(q, ids, robot=spec)
    ticks = ticks + rng.uniform(-noise_ticks, noise_ticks, ticks.shape)
    ticks = np.clip(np.round(ticks), 0, units.TICKS_MAX).astype(int)
    return Recording(**{**rec.__dict__, "position_ticks": ticks})


def step_recording(
    rng: np.random.Generator,
    truth: RobotParams,
    *,
    servo_id: int = 13,
    slopes: Sequence[int] = (16, 32, 64),
    step_ticks: int = 60,
    hold_s: float = 0.15,
    step_s: float = 0.45,
    rate_hz: float = 100.0,
    noise_ticks: float = 1.0,
    sim: Simulator | None = None,
) -> Recording:
    """A step test on the stand: per slope, hold the ready pose, step ``servo_id`` by
    ``step_ticks`` for ``step_s``, step back for ``step_s``; only ``servo_id`` is read."""
    spec = get_robot(truth.name)
    ready = np.array(spec.ready_pose_ticks)
    (col,) = spec.index(np.array([servo_id]))
    block = hold_s + 2 * step_s
    goal_t, goals, slope_rows = [], [], []
    for b, slope in enumerate(slopes):
        t0 = b * block
        for t, delta in ((t0, 0), (t0 + hold_s, step_ticks), (t0 + hold_s + step_s, 0)):
            row = ready.copy()
            row[col] += delta
            goal_t.append(t)
            goals.append(row)
            slope_rows.append(slope)
    sample_t = _sample_times(block * len(slopes), 1, rate_hz)
    rec = Recording(
        robot=truth.name,
        kind="step",
        servo_ids=tuple(spec.servo_ids),
        sampled_ids=(servo_id,),
        goal_t_s=np.array(goal_t),
        goal_ticks=np.array(goals),
        goal_slope=np.array(slope_rows),
        sample_t_s=sample_t,
        position_ticks=np.full(sample_t.shape, 512),
        mass_kg=truth.mass_kg,
        settings={"test": "step", "servo_id": servo_id, "synthetic": True},
    )
    with _sim(sim) as s:
        return _observe(rng, rec, truth, noise_ticks, s)


class SwayGait:
    """A small gait about the ready pose: the body sways side to side (hip and ankle
    roll) while the knees bend and stretch twice a cycle; it stays upright."""

    def __init__(self, robot: RobotParams, period_s: float = 1.0, amplitude_ticks: float = 25):
        self.spec = robot.spec
        self.period_s = period_s
        self.ready = pose.ready_pose_rad(self.spec)
        a = amplitude_ticks * units.RAD_PER_TICK
        shape = np.zeros((2, self.spec.num_servos))  # rows: sway (sin), bend (1 - cos 2x)
        for sid, sway, bend in (
            (9, 1, 0), (10, 1, 0), (17, -1, 0), (18, -1, 0),
            (11, 0, -0.5), (12, 0, 0.5), (13, 0, 1), (14, 0, -1), (15, 0, 0.5), (16, 0, -0.5),
            (1, 0.5, 0), (2, 0.5, 0),
        ):  # fmt: skip
            (c,) = self.spec.index(np.array([sid]))
            shape[:, c] = sway * a, bend * a
        self.shape = shape

    def joint_targets(self, time_s: np.ndarray) -> np.ndarray:
        x = 2 * np.pi * np.asarray(time_s, dtype=float)[:, None] / self.period_s
        return self.ready + np.sin(x) * self.shape[0] + 0.5 * (1 - np.cos(2 * x)) * self.shape[1]


GAIT_SAMPLED_IDS = (9, 11, 13, 15, 17, 10, 12, 14, 16, 18)
"""The leg servos a synthetic gait recording reads."""


def gait_recording(
    rng: np.random.Generator,
    truth: RobotParams,
    gait=None,
    *,
    num_cycles: int = 1,
    control_period_s: float = 0.024,
    sampled_ids: Sequence[int] = GAIT_SAMPLED_IDS,
    rate_hz: float = 50.0,
    noise_ticks: float = 1.0,
    sim: Simulator | None = None,
) -> Recording:
    """A gait played on the floor: goal rows every ``control_period_s`` in whole ticks
    (as the live player sends them), ``sampled_ids`` read at ``rate_hz``."""
    spec = get_robot(truth.name)
    gait = gait or SwayGait(truth)
    duration = num_cycles * float(gait.period_s)
    goal_t = np.arange(0.0, duration + 1e-9, control_period_s)
    goals = np.round(units.rad_to_ticks(gait.joint_targets(goal_t), robot=spec)).astype(int)
    sample_t = _sample_times(duration, len(sampled_ids), rate_hz)
    rec = Recording(
        robot=truth.name,
        kind="gait",
        servo_ids=tuple(spec.servo_ids),
        sampled_ids=tuple(sampled_ids),
        goal_t_s=goal_t,
        goal_ticks=goals,
        goal_slope=np.full(len(goal_t), truth.servo.compliance_slope),
        sample_t_s=sample_t,
        position_ticks=np.full(sample_t.shape, 512),
        mass_kg=truth.mass_kg,
        settings={"test": "gait", "synthetic": True},
    )
    with _sim(sim) as s:
        return _observe(rng, rec, truth, noise_ticks, s)


class _sim:  # noqa: N801 -- a context manager: the caller's simulator or a new one
    def __init__(self, sim: Simulator | None):
        self.sim, self.own = sim, sim is None

    def __enter__(self) -> Simulator:
        if self.own:
            self.sim = Simulator(num_threads=1)
        return self.sim

    def __exit__(self, *exc: object) -> None:
        if self.own:
            self.sim.close()


SERVO_TEST_RATE_HZ = 400.0
"""Reads per second of the one servo a calibration test samples: a read every 2.5 ms
(a request and its 8-byte status packet, 1-2 ms at 1 Mbps with the USB latency timer
at 1 ms, plus the wait for the next free slot between goal rows)."""


def servo_test_recording(
    rng: np.random.Generator,
    truth: RobotParams,
    servo_id: int,
    *,
    slopes: Sequence[int] | None = None,
    moving_speed: int = 400,
    rate_hz: float = SERVO_TEST_RATE_HZ,
    noise_ticks: float = 1.0,
    sim: Simulator | None = None,
) -> Recording:
    """What ``evogait calibrate`` records of servo ``servo_id`` on ``truth`` (robot hung
    on the stand): the rows of ``servotest.servo_test`` sent at ``moving_speed``, only
    that servo read, at ``rate_hz`` with a uniform read jitter of a quarter period,
    rounded to whole ticks after +-``noise_ticks`` of uniform noise."""
    from dataclasses import replace

    from evogait.servotest import DEFAULT_SLOPES, servo_test

    spec = get_robot(truth.name)
    test = servo_test(DEFAULT_SLOPES if slopes is None else slopes)
    ready = np.asarray(spec.ready_pose_ticks, dtype=int)
    (col,) = spec.index(np.array([servo_id]))
    goals = np.tile(ready, (len(test.offsets), 1))
    goals[:, col] += test.offsets
    period = 1.0 / rate_hz
    t = np.arange(0.0, test.duration_s, period) + 0.002
    t = t + rng.uniform(-0.25 * period, 0.25 * period, t.shape)
    rec = Recording(
        robot=truth.name,
        kind="step",
        servo_ids=tuple(spec.servo_ids),
        sampled_ids=(int(servo_id),),
        goal_t_s=test.times_s,
        goal_ticks=goals,
        goal_slope=test.slopes,
        sample_t_s=np.sort(t)[:, None],
        position_ticks=np.full((len(t), 1), 512),
        mass_kg=truth.mass_kg,
        settings={
            "test": "servo",
            "servo_id": int(servo_id),
            "slopes": [int(s) for s in dict.fromkeys(test.slopes.tolist())],
            "moving_speed": int(moving_speed),
            "synthetic": True,
        },
    )
    played = replace(truth, servo=replace(truth.servo, moving_speed=int(moving_speed)))
    with _sim(sim) as s:
        return _observe(rng, rec, played, noise_ticks, s)
