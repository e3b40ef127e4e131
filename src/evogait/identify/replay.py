"""Replay a recording in the simulator and measure how far the model is from it.

A recording (``evogait.recording``) holds the goal rows the controller sent and the
positions the servos reported. ``segments`` cuts it into the pieces simulated on their
own: a gait recording is one piece on the floor, starting standing in its first goal
row (the simulator's usual start) with recording time 0 at the first goal; a step
recording is one piece per run of equal ``goal_slope``, each on the stand
(``RobotParams.on_stand``) at that compliance slope, starting settled under the
segment's first goal row. ``ReplayGait`` is a segment as a gait: the zero-order hold
of its goal rows. It is played with the servo chain's control period off (the hold is
in the data) and quantisation off (the goals are ticks already); latency and every
other parameter come from the candidate robot. The simulated joint angles, recorded
every physics step, are interpolated at the recorded sample times and compared with
the recorded positions: ``replay_error`` is the RMS over sampled servos and samples,
in ticks.

A replay is bounded like every simulation of evogait: all its segments together, their
settles included, simulate at most ``sim.config.MAX_SIMULATED_S`` (an hour), and a
recording has at most MAX_SEGMENTS segments; ``segments`` refuses more, one line.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from evogait import units
from evogait.recording import Recording, RecordingError
from evogait.robot import get_robot, pose
from evogait.robot.params import RobotParams
from evogait.sim.config import MAX_SIMULATED_S
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario

SETTLE_S = {"gait": 0.5, "step": 0.3}
"""Time the robot holds a segment's first goal row before it starts (s): standing on
the floor for a gait, hanging on the stand for a step test."""
MAX_SEGMENTS = 10_000
"""Most segments (runs of one compliance slope) of a recording. No real recording
reaches it within the hour a replay may simulate: ``evogait record --test step`` changes
the slope once per block of 1 + 4 x steps rows held >= 100 ms, at most every 0.5 s, so
7,200 times an hour (and 10,000 settles alone would simulate 3,000 s)."""
UNSTABLE_PENALTY_TICKS = 1000.0
"""Error of a sample the simulation never reached (unstable physics)."""


@dataclass(frozen=True)
class ReplayGait:
    """The zero-order hold of goal rows as a gait (``sim.rollout.GaitLike``).

    Gait time 0 is the first goal row; a servo that was not commanded holds ``rest_rad``.
    """

    goal_t_s: np.ndarray
    """(G,) times of the goal rows, s, from the segment's start."""
    goal_rad: np.ndarray
    """(G, num_servos) goals in rad, the robot's servo order."""
    period_s: float
    """Length played: to the last sample of the segment."""

    def joint_targets(self, time_s: np.ndarray) -> np.ndarray:
        row = np.searchsorted(self.goal_t_s, np.asarray(time_s, dtype=float) + 1e-9, "right")
        return self.goal_rad[np.clip(row - 1, 0, len(self.goal_rad) - 1)]


@dataclass(frozen=True)
class Segment:
    """A piece of a recording simulated on its own."""

    gait: ReplayGait
    on_stand: bool
    slope: int | None
    """Compliance slope of a step segment (None: the robot's own, for a gait)."""
    sample_t_s: np.ndarray
    """(S, k) sample times from the segment's start."""
    position_rad: np.ndarray
    """(S, k) recorded positions in rad."""
    sampled: np.ndarray
    """(k,) column of each sampled servo in the robot's servo order."""


def segments(rec: Recording) -> list[Segment]:
    """The recording cut into segments (module docstring); RecordingError (one line) if
    none is usable, or if it has more than MAX_SEGMENTS or its replay would simulate more
    than MAX_SIMULATED_S."""
    spec = get_robot(rec.robot)
    if rec.kind == "gait":
        edges = [0, len(rec.goal_t_s)]
    else:
        change = np.flatnonzero(np.diff(rec.goal_slope)) + 1
        if len(change) >= MAX_SEGMENTS:
            raise RecordingError(
                f"recording: goal_slope: {len(change)} slope changes; a replay takes at most "
                f"{MAX_SEGMENTS - 1}"
            )
        edges = [0, *change.tolist(), len(rec.goal_t_s)]
    # The last column of a sample row is its latest read (sample times never decrease).
    row_t = rec.sample_t_s[:, -1]
    bounds = []
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        first = int(np.searchsorted(row_t, rec.goal_t_s[a], "left"))
        last = len(row_t) if i == len(edges) - 2 else int(np.searchsorted(row_t, rec.goal_t_s[b]))
        if first < last:
            bounds.append((a, b, first, last))
    if not bounds:
        raise RecordingError("recording: sample_t_s: no sample after the first goal")
    settle = SETTLE_S[rec.kind]
    simulated = sum(settle + row_t[last - 1] - rec.goal_t_s[a] for a, _, _, last in bounds)
    if simulated > MAX_SIMULATED_S:
        raise RecordingError(
            f"recording: sample_t_s: a replay would simulate {simulated:.1f} s "
            f"in {len(bounds)} segment(s); at most {MAX_SIMULATED_S:g} s: cut the recording"
        )
    goal_cols = spec.index(np.array(rec.servo_ids))
    sampled = spec.index(np.array(rec.sampled_ids))
    rest = pose.ready_pose_rad(spec)
    goals = np.tile(rest, (len(rec.goal_t_s), 1))
    goals[:, goal_cols] = units.ticks_to_rad(rec.goal_ticks, np.array(rec.servo_ids), robot=spec)
    position = units.ticks_to_rad(rec.position_ticks, np.array(rec.sampled_ids), robot=spec)
    out = []
    for a, b, first, last in bounds:
        t0 = float(rec.goal_t_s[a])
        t = rec.sample_t_s[first:last] - t0
        gait = ReplayGait(rec.goal_t_s[a:b] - t0, goals[a:b], float(t.max()) + 0.01)
        slope = None if rec.kind == "gait" else int(rec.goal_slope[a])
        out.append(Segment(gait, rec.kind == "step", slope, t, position[first:last], sampled))
    return out


def segment_params(seg: Segment, params: RobotParams) -> RobotParams:
    """The robot a segment is played on: the candidate's, with the replay's servo chain."""
    servo = replace(params.servo, control_period_s=0.0, quantise_goals=False)
    if seg.slope is not None:
        servo = replace(servo, compliance_slope=seg.slope, joint_slopes=())
    return replace(params, servo=servo, on_stand=seg.on_stand)


def simulate_segment(sim: Simulator, seg: Segment, params: RobotParams) -> np.ndarray:
    """(S, k) simulated positions in rad at the segment's sample times (NaN: not reached)."""
    robot = segment_params(seg, params)
    kind = "step" if seg.on_stand else "gait"
    sc = Scenario(
        robot=robot,
        num_cycles=1,
        settle_s=SETTLE_S[kind],
        record_dt=robot.sim_dt,
        stop_on_fall=False,
    )
    (traj,) = sim.run([seg.gait], sc)
    q = traj.qpos[:, seg.sampled]
    t = traj.time_s
    out = np.empty_like(seg.sample_t_s)
    for j in range(q.shape[1]):
        out[:, j] = np.interp(seg.sample_t_s[:, j], t, q[:, j], right=np.nan)
    if traj.unstable:
        out[seg.sample_t_s > t[-1]] = np.nan
    return out


def squared_errors(
    sim: Simulator, segs: Sequence[Segment], params: RobotParams
) -> tuple[float, int]:
    """(sum of squared errors in ticks^2, number of samples) over all segments."""
    total, count = 0.0, 0
    for seg in segs:
        diff = (simulate_segment(sim, seg, params) - seg.position_rad) / units.RAD_PER_TICK
        diff = np.where(np.isfinite(diff), diff, UNSTABLE_PENALTY_TICKS)
        total += float(np.sum(diff**2))
        count += diff.size
    return total, count


def replay_error(sim: Simulator, segs: Sequence[Segment], params: RobotParams) -> float:
    """RMS error in ticks of ``params`` replaying the segments (module docstring)."""
    total, count = squared_errors(sim, segs, params)
    return float(np.sqrt(total / max(count, 1)))
