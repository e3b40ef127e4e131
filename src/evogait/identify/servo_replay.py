"""Replaying servo calibration recordings: every servo's values and their replay.

The coordinates fitted per servo (``PER_SERVO``, each in its box), how a set of values
becomes a robot (``with_servo_values``), and ``Replays``: every servo's recording
simulated together, each servo's residuals (simulated - recorded, ticks) on its own
recording. Used by ``identify.per_servo`` (the stages) and ``identify.servo_lsq`` (the
least-squares fits and the uncertainty).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from evogait import units
from evogait.identify.replay import (
    SETTLE_S,
    UNSTABLE_PENALTY_TICKS,
    Segment,
    segment_params,
    segments,
)
from evogait.recording import Recording
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario

PER_SERVO: Mapping[str, tuple[str, float, float]] = {
    "latency_s": ("joint_latencies_s", 0.0, 0.1),
    "stiffness_scale": ("joint_stiffness_scales", 0.3, 2.5),
    "margin_ticks": ("joint_margins_ticks", 0.0, 8.0),
    "punch_scale": ("joint_punch_scales", 0.0, 4.0),
    "zero_offset_ticks": ("joint_zero_offsets_ticks", -16.0, 16.0),
}
"""Per-servo coordinate -> (ServoParams table, lo, hi): the box each is searched in."""
STEPS = {
    "latency_s": 0.005,
    "stiffness_scale": 0.05,
    "margin_ticks": 0.5,
    "punch_scale": 0.2,
    "zero_offset_ticks": 0.5,
}
"""Central-difference half steps of the uncertainty, physical units (a latency step of
two physics steps: a dead time moves the replay only in whole steps)."""
LM_STEPS = {**{c: STEPS[c] for c in STEPS}, "latency_s": 0.0025}
"""Forward-difference steps of the Levenberg-Marquardt refinement (a dead time: one
physics step)."""


def moving_speed_of(rec: Recording) -> int:
    speed = rec.settings.get("moving_speed", 0) if isinstance(rec.settings, Mapping) else 0
    ok = isinstance(speed, int) and not isinstance(speed, bool) and 0 <= speed <= 1023
    return int(speed) if ok else 0


class Replays:
    """Every servo's segments, simulated together: per servo, its residuals in ticks."""

    def __init__(self, sim: Simulator, recs: Mapping[int, Recording]):
        self.sim = sim
        self.ids = sorted(recs)
        self.speed = {sid: moving_speed_of(rec) for sid, rec in recs.items()}
        self.segs: dict[int, list[Segment]] = {sid: segments(rec) for sid, rec in recs.items()}
        self.calls = 0

    def residuals(self, params: RobotParams) -> dict[int, np.ndarray]:
        """Per servo, (simulated - recorded) in ticks over its samples (unreached samples
        count UNSTABLE_PENALTY_TICKS)."""
        self.calls += 1
        groups: dict[tuple, list[tuple[int, int, Segment]]] = {}
        for sid in self.ids:
            for k, seg in enumerate(self.segs[sid]):
                groups.setdefault((seg.slope, self.speed[sid]), []).append((sid, k, seg))
        out: dict[int, list[np.ndarray]] = {sid: [] for sid in self.ids}
        for (_, speed), items in groups.items():
            robot = segment_params(items[0][2], params)
            robot = replace(robot, servo=replace(robot.servo, moving_speed=speed))
            sc = Scenario(
                robot=robot,
                num_cycles=1,
                settle_s=SETTLE_S["step"],
                record_dt=robot.sim_dt,
                stop_on_fall=False,
            )
            trajs = self.sim.run([seg.gait for _, _, seg in items], sc)
            for (sid, _, seg), traj in zip(items, trajs, strict=True):
                q = traj.qpos[:, seg.sampled[0]]
                sim_q = np.interp(seg.sample_t_s[:, 0], traj.time_s, q, right=np.nan)
                diff = (sim_q - seg.position_rad[:, 0]) / units.RAD_PER_TICK
                out[sid].append(np.where(np.isfinite(diff), diff, UNSTABLE_PENALTY_TICKS))
        return {sid: np.concatenate(v) for sid, v in out.items()}


def rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(r**2))) if r.size else 0.0


def with_servo_values(base: RobotParams, values: Mapping[int, Mapping[str, float]]) -> RobotParams:
    """``base`` with each servo's ``PER_SERVO`` values in its tables (others unchanged)."""
    servo = base.servo
    tables = {}
    for coord, (table, _, _) in PER_SERVO.items():
        own = dict(getattr(servo, table))
        for sid, v in values.items():
            own[int(sid)] = float(v[coord])
        tables[table] = tuple(sorted(own.items()))
    return replace(base, servo=replace(servo, **tables))


def nominal_values(base: RobotParams, servo_id: int) -> dict[str, float]:
    """The ``PER_SERVO`` values ``base`` gives servo ``servo_id``."""
    sv = base.servo
    return {
        "latency_s": sv.latency_of(servo_id),
        "stiffness_scale": dict(sv.joint_stiffness_scales).get(servo_id, 1.0),
        "margin_ticks": float(sv.margin_ticks_of(servo_id)),
        "punch_scale": dict(sv.joint_punch_scales).get(servo_id, 1.0),
        "zero_offset_ticks": sv.zero_offset_ticks_of(servo_id),
    }


LO = np.array([lo for _, lo, _ in PER_SERVO.values()])
HI = np.array([hi for _, _, hi in PER_SERVO.values()])
COORDS = tuple(PER_SERVO)


def to_values(x: np.ndarray) -> dict[str, float]:
    v = LO + np.clip(x, 0.0, 1.0) * (HI - LO)
    return dict(zip(COORDS, (float(a) for a in v), strict=True))


def to_unit(values: Mapping[str, float]) -> np.ndarray:
    v = np.array([values[c] for c in COORDS])
    return np.clip((v - LO) / (HI - LO), 0.0, 1.0)


__all__ = [
    "COORDS",
    "HI",
    "LM_STEPS",
    "LO",
    "PER_SERVO",
    "STEPS",
    "Replays",
    "moving_speed_of",
    "nominal_values",
    "rms",
    "to_unit",
    "to_values",
    "with_servo_values",
]
