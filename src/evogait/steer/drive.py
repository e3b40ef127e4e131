"""Closed-loop driving in simulation: walk a steering set's robot to a goal.

``drive`` plays a ``Timeline`` that grows while it plays: the simulator calls back after
every ``chunk_s`` of simulated time (``Simulator.run(on_chunk=...)``), and whenever the
timeline would run out before the next call, the goal-seeking controller
(``steer.controller.decide``) picks what follows the current cycle:

- the same role: one more plain cycle (``Timeline.loop(gait, 1, fade_in=False,
  fade_out=False)``);
- another role: a fade-out cycle of the current gait, a ramp straight to the new gait's
  mean pose (within the speed cap), the new gait's fade-in cycle;
- ``STOP``: a fade-out cycle, a ramp to the ready pose, and the ready pose held.

The rollout ends once the robot has stood ``STAND_S`` in the ready pose after stopping
(reached if that is within ``max_time_s`` and P lies within the tolerance of the goal),
or at ``max_time_s`` of simulated time. The timeline's length is fixed beforehand
(``horizon_s``: the simulator fixes its control step from it) and starts with the ready
pose held ``LEAD_S``; the start frame (x along the start heading, y to the left) is the
torso's pose at the first callback past t = 0, standing in that pose.

Each role's effect (``steer.effects.measure_effects``) is measured once per set on the
base robot, before any trial: what its driver knows. While driving, the pose a decision sees is the
mean over the playing gait's last cycle of every physics step's pose (the simulator's
``chunk_sensors``; a walking torso sways by about 10 degrees each way), carried on to
the boundary; and once a stretch of a role
has been seen to its end, that role's effect is rescaled by how far it actually went
along its own way (``LEARN_*``): on a variant whose turn-right turns a seventh of the
nominal, the next turns right are longer. Trials run on threads, each on its own
``Simulator``, gathered in order: the worker count never changes a bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from evogait.errors import InputError
from evogait.robot.params import RobotParams
from evogait.robust import RandomiseConfig, draws, quantiles, wilson_interval
from evogait.robust import apply as apply_draw
from evogait.steer.controller import (
    AXES,
    STOP,
    ControllerConfig,
    ControllerState,
    Delta,
    Effects,
    apply,
    axis_value,
    decide,
    scaled_effects,
)
from evogait.steer.effects import (
    LEAD_S,
    STAND_S,
    check_robot,
    new_timeline,
    quat_yaw,
)
from evogait.steer.gaitset import ROLES, GaitSet
from evogait.steer.timeline import Timeline, mean_pose, ready_pose
from evogait.transfer.calibration import DEFAULT_SPEED_CAP

STOP_FRACTION = 0.5
"""Default stop radius as a fraction of the tolerance (the rest pose is a prediction)."""
MAX_GOAL_M = 100.0
"""Farthest goal, m from the start."""
MAX_TIME_S = 3000.0
"""Longest drive in simulated s."""
PATH_EVERY_S = 0.5
"""Time between path rows in a trial's JSON."""
LEARN_RATE = 0.5
"""Weight of a stretch's observed scale against the role's scale so far (``_Driver``)."""
LEARN_CLIP = (0.2, 2.0)
"""Bounds of one observed scale."""
LEARN_MIN = (0.02, 0.02, math.radians(5.0))
"""Least nominal move along a role's way (m ahead, m left, rad) that is learned from."""


@dataclass(frozen=True)
class DriveConfig:
    """Where to drive and how long it may take."""

    goal_xy: tuple[float, float]
    """Goal (X m, Y m) in the start frame: X along the start heading, Y to its left."""
    max_time_s: float = 90.0
    """Simulated seconds the drive may take, from the start of the timeline."""
    tolerance_m: float = 0.15
    """Reached: standing after stopping with P within this of the goal."""
    chunk_s: float = 0.08
    """Simulated time between two callbacks (a decision is at most this late)."""
    speed_cap: int = DEFAULT_SPEED_CAP
    """AX-12 moving-speed units the ramps between poses keep to."""
    controller: ControllerConfig | None = None
    """The controller's thresholds; None: the defaults with a stop radius of
    ``STOP_FRACTION`` times the tolerance."""

    def __post_init__(self) -> None:
        gx, gy = (float(v) for v in self.goal_xy)
        if not (math.isfinite(gx) and math.isfinite(gy)) or math.hypot(gx, gy) > MAX_GOAL_M:
            raise InputError(f"`goal` must be finite and within {MAX_GOAL_M:g} m of the start")
        if not 0 < self.max_time_s <= MAX_TIME_S:
            raise InputError(f"`max_time` must be in (0, {MAX_TIME_S:g}] s, got {self.max_time_s}")
        if not 0 < self.tolerance_m <= 10.0:
            raise InputError(f"`tolerance` must be in (0, 10] m, got {self.tolerance_m}")
        if not 0.01 <= self.chunk_s <= LEAD_S / 2:
            raise ValueError(f"chunk_s must be in [0.01, {LEAD_S / 2}] s, got {self.chunk_s}")

    @property
    def control(self) -> ControllerConfig:
        """The controller's config (``controller`` or the defaults)."""
        if self.controller is not None:
            return self.controller
        return ControllerConfig(stop_radius_m=STOP_FRACTION * self.tolerance_m)

    @property
    def horizon_s(self) -> float:
        """The timeline's fixed length: the max time and two chunks."""
        return self.max_time_s + 2.0 * self.chunk_s


@dataclass(frozen=True, eq=False)
class DriveResult:
    """One drive: how it ended, the path walked and the roles played."""

    goal_xy: tuple[float, float]
    reached: bool
    """Stood after stopping, not fallen, with P within the tolerance of the goal."""
    stopped: bool
    """Decided to stop and stood ``STAND_S`` in the ready pose (not cut off by the time)."""
    fell: bool
    """Fell or went numerically unstable."""
    final_xy: tuple[float, float]
    """P at the end, start frame, m."""
    final_error_m: float
    """Distance of P from the goal at the end."""
    time_s: float
    """Simulated time at the end of the rollout."""
    time_to_reach_s: float | None
    """When reached: the time it had stood ``STAND_S`` in the ready pose after stopping
    (the rollout ends at the next callback, within ``chunk_s``); else None."""
    path: np.ndarray
    """(n, 4): time s, x m, y m, yaw rad (unwrapped) of P and the torso, start frame,
    every recorded sample."""
    roles: tuple[tuple[str, float, float], ...]
    """(role, start s, end s) of each stretch a role played (fades included), in order;
    stretches past the end of the rollout are cut there."""
    decisions: tuple[tuple[float, str, str], ...]
    """(time s, action, reason) of every decision."""
    origin: tuple[float, float, float]
    """The start frame in the world: P's x, y (m) and the torso's yaw (rad)."""
    timeline: Timeline = field(repr=False)
    traj: Any = field(repr=False)
    """The rollout's Trajectory (world frame)."""

    @property
    def lateral_error_m(self) -> float:
        """|Y - y| at the end: the error across the start heading."""
        return abs(self.goal_xy[1] - self.final_xy[1])

    def to_json(self) -> dict[str, Any]:
        """The result as plain JSON values (the path every ``PATH_EVERY_S``)."""
        every = max(1, int(round(PATH_EVERY_S / _sample_dt(self.path))))
        rows = self.path[::every]
        return {
            "reached": self.reached,
            "stopped": self.stopped,
            "fell": self.fell,
            "final_x_m": self.final_xy[0],
            "final_y_m": self.final_xy[1],
            "final_error_m": self.final_error_m,
            "lateral_error_m": self.lateral_error_m,
            "time_s": self.time_s,
            "time_to_reach_s": self.time_to_reach_s,
            "roles": [{"role": r, "start_s": a, "end_s": b} for r, a, b in self.roles],
            "num_decisions": len(self.decisions),
            "path": [_path_row(row) for row in rows],
        }


def _path_row(row: np.ndarray) -> list[float]:
    """[t s, x m, y m, yaw deg], rounded for JSON."""
    t, x, y, yaw = (float(v) for v in row)
    return [round(t, 3), round(x, 4), round(y, 4), round(math.degrees(yaw), 2)]


def _sample_dt(path: np.ndarray) -> float:
    return float(path[1, 0] - path[0, 0]) if len(path) > 1 else 0.02


# ------------------------------------------------------------------ one drive
class _Driver:
    """The ``on_chunk`` hook of one drive: extends its timeline cycle by cycle.

    The pose a decision sees is the mean over the last cycle of the gait playing (since
    its fade-in began) of P and the torso's yaw at every physics step (the simulator's
    ``chunk_sensors``), at their mean time: the torso's sway within a cycle
    (``measure_effects``) would otherwise be read as a heading error.
    """

    def __init__(self, gaits: GaitSet, cfg: DriveConfig, effects: Effects, sim_dt: float):
        self.gaits, self.cfg, self.effects = gaits, cfg, effects
        self.control = cfg.control
        self.sim_dt = float(sim_dt)
        spec = gaits.spec
        self.sensors = (spec.tracked_pos_sensor, spec.torso_quat_sensor)
        self.tl = new_timeline(gaits, cfg.speed_cap, cfg.horizon_s)
        self.tl.hold(max(LEAD_S, 2.0 * cfg.chunk_s), "ready")
        self.ahead_s = cfg.chunk_s + 2.0 * sim_dt  # the next chunk asks up to t + chunk_s
        self.means = {role: mean_pose(gaits[role]) for role in ROLES}
        self.longest_s = max(float(gaits[role].period_s) for role in ROLES)
        self.state = ControllerState()
        self.origin: tuple[float, float, float] | None = None
        self.end_s: float | None = None  # standing after stopping from here on
        self.stood = False
        self.decisions: list[tuple[float, str, str]] = []
        self.samples: list[np.ndarray] = []  # per chunk (n, 4): t, x, y, yaw (unwrapped)
        self.stretch_s = 0.0  # when the playing role's fade-in began
        self.scales = {role: 1.0 for role in ROLES}
        self.scaled = dict(effects)
        self.boundary: list[tuple[float, float, float]] = []  # pose at each decision's boundary
        # The stretch playing: (role, decision that began it, role before, plain cycles).
        self.stretch: tuple[str, int, str | None, int] | None = None
        self.pending: tuple[str, int, str | None, int, str] | None = None  # ended, not yet seen

    def record(self, t: float, p: np.ndarray, q: np.ndarray) -> None:
        """Keep a chunk's poses in the start frame (p (n, 3), q (n, 4), the last at t)."""
        x0, y0, yaw0 = self.origin
        c, s = math.cos(yaw0), math.sin(yaw0)
        dx, dy = p[:, 0] - x0, p[:, 1] - y0
        yaw = np.unwrap(quat_yaw(q) - yaw0)
        last = self.samples[-1][-1, 3] if self.samples else 0.0
        yaw = yaw - 2.0 * math.pi * round((yaw[0] - last) / (2.0 * math.pi))
        times = t - self.sim_dt * np.arange(len(p) - 1, -1, -1)
        self.samples.append(np.column_stack([times, c * dx + s * dy, -s * dx + c * dy, yaw]))
        while len(self.samples) > 2 and self.samples[1][0, 0] < t - 2.0 * self.longest_s:
            self.samples.pop(0)  # older than any window

    def __call__(
        self, index: int, t: float, p: np.ndarray, q: np.ndarray, sensors: dict | None = None
    ) -> bool:
        if self.origin is None:
            if t < 0:  # the scenario's settle phase
                return False
            self.origin = (float(p[0]), float(p[1]), float(quat_yaw(q)))
        if self.end_s is not None:
            self.stood = t >= self.end_s - 1e-9
            return self.stood or t >= self.cfg.max_time_s
        if t >= self.cfg.max_time_s:
            return True
        if sensors is None:  # the last step only
            self.record(t, np.asarray(p)[None], np.asarray(q)[None])
        else:
            self.record(t, sensors[self.sensors[0]], sensors[self.sensors[1]])
        while self.end_s is None and self.tl.covered_s < t + self.ahead_s:
            self.step()
        return False

    def averaged(self) -> tuple[float, tuple[float, float, float]]:
        """(mean time, mean pose) of the steps in the playing role's last cycle."""
        last = self.samples[-1][-1]
        role = self.state.role
        if role is None:
            return float(last[0]), (float(last[1]), float(last[2]), float(last[3]))
        since = max(self.stretch_s, float(last[0]) - float(self.gaits[role].period_s))
        rows = np.concatenate(self.samples)
        rows = rows[rows[:, 0] > since]
        m = rows.mean(axis=0) if len(rows) else last
        return float(m[0]), (float(m[1]), float(m[2]), float(m[3]))

    def step(self) -> None:
        """Decide at the boundary ``covered_s`` and append what follows it."""
        tl, role = self.tl, self.state.role
        t, pose = self.averaged()
        if role is not None:
            lead = max(0.0, (tl.covered_s - t) / float(self.gaits[role].period_s))
            pose = apply(self.scaled[role].cycle.times(lead), pose)
        self.boundary.append(pose)
        self.learn()
        dec = decide(pose, self.cfg.goal_xy, self.state, self.control, self.scaled)
        self.decisions.append((float(self.samples[-1][-1, 0]), dec.action, dec.reason))
        k = len(self.boundary) - 1
        if dec.action == role:
            tl.loop(self.gaits[role], 1, fade_in=False, fade_out=False, label=role)
            r, i, before, n = self.stretch
            self.stretch = (r, i, before, n + 1)
        else:
            if role is not None:
                tl.loop(self.gaits[role], 1, fade_in=False, fade_out=True, label=f"{role} fade-out")
                r, i, before, n = self.stretch
                self.pending = (r, i, before, n, dec.action)
            if dec.action == STOP:
                tl.ramp_to(ready_pose(self.gaits.spec), "to ready")
                self.end_s = tl.covered_s + STAND_S
                tl.hold(STAND_S + self.ahead_s + self.cfg.chunk_s, "stand")
            else:
                new = dec.action
                tl.ramp_to(self.means[new], f"to {new}")
                self.stretch_s = tl.covered_s
                tl.loop(self.gaits[new], 1, fade_in=True, fade_out=False, label=f"{new} fade-in")
                self.stretch = (new, k, role, 0)
        self.state = dec.state

    def learn(self) -> None:
        """Rescale the role of the stretch that ended one decision ago by how far it
        actually went along its own way (``LEARN_*``)."""
        if self.pending is None:
            return
        role, i, before, cycles, after = self.pending
        self.pending = None
        nominal = self.effects[role]
        own = nominal.fade_in.then(nominal.cycle.times(cycles)).then(nominal.fade_out)
        expected = axis_value(own, role)
        if expected < LEARN_MIN[AXES[role][0]]:
            return  # too little to measure (or the wrong way even on the nominal robot)
        other = 0.0
        if before is not None:
            other += axis_value(self.scaled[before].fade_out, role)
        other += axis_value(self.scaled[after].fade_in, role)
        x0, y0, yaw0 = self.boundary[i]
        x1, y1, yaw1 = self.boundary[-1]
        c, s = math.cos(yaw0), math.sin(yaw0)
        seen = Delta(c * (x1 - x0) + s * (y1 - y0), -s * (x1 - x0) + c * (y1 - y0), yaw1 - yaw0)
        ratio = (axis_value(seen, role) - other) / expected
        ratio = min(max(ratio, LEARN_CLIP[0]), LEARN_CLIP[1])
        self.scales[role] = (1 - LEARN_RATE) * self.scales[role] + LEARN_RATE * ratio
        self.scaled = scaled_effects(self.effects, self.scales)


def _role_spans(tl: Timeline, end_s: float) -> tuple[tuple[str, float, float], ...]:
    """Consecutive loop segments of one role merged into (role, start, end), cut at end_s."""
    spans: list[list] = []
    for start, stop, label in tl.labels():
        if start >= end_s:
            break
        role = label.removesuffix(" fade-in").removesuffix(" fade-out")
        if role not in ROLES:
            continue
        stop = min(stop, end_s)
        if spans and spans[-1][0] == role and abs(spans[-1][2] - start) < 1e-9:
            spans[-1][2] = stop
        else:
            spans.append([role, start, stop])
    return tuple((r, float(a), float(b)) for r, a, b in spans)


def drive(gaits: GaitSet, params: RobotParams, cfg: DriveConfig, effects: Effects) -> DriveResult:
    """Drive ``gaits``' robot ``params`` to ``cfg.goal_xy`` (module docstring).

    Args:
      gaits: the steering set.
      params: the simulated robot (the nominal one or a random variant).
      cfg: goal, time limit, tolerance.
      effects: the set's role effects (``measure_effects`` on the base robot).

    Returns:
      A DriveResult.
    """
    from evogait.metrics import fell as has_fallen
    from evogait.robot import pose as robot_pose
    from evogait.robot.build import build_model
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    check_robot(gaits, params)
    driver = _Driver(gaits, cfg, effects, params.sim_dt)
    scenario = Scenario(robot=params, duration_s=cfg.horizon_s, chunk_s=cfg.chunk_s)
    with Simulator(1) as sim:
        (traj,) = sim.run([driver.tl], scenario, on_chunk=driver, chunk_sensors=driver.sensors)
    z_fall, _ = robot_pose.fall_limits(build_model(params), params.spec)
    fell = bool(has_fallen(traj, z_fall) or traj.unstable)
    if driver.origin is None:  # ended before the first callback: the first sample
        driver.origin = (
            float(traj.p_pos[0, 0]),
            float(traj.p_pos[0, 1]),
            float(quat_yaw(traj.torso_quat[0])),
        )
    x0, y0, yaw0 = driver.origin
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = traj.p_pos[:, 0] - x0, traj.p_pos[:, 1] - y0
    yaw = np.unwrap(quat_yaw(traj.torso_quat)) - yaw0
    yaw = yaw - 2 * math.pi * round(float(yaw[0]) / (2 * math.pi))
    path = np.column_stack([traj.time_s, c * dx + s * dy, -s * dx + c * dy, yaw])
    final = (float(path[-1, 1]), float(path[-1, 2]))
    error = math.hypot(cfg.goal_xy[0] - final[0], cfg.goal_xy[1] - final[1])
    stopped = driver.stood and not fell
    reached = bool(stopped and error <= cfg.tolerance_m)
    end_s = float(traj.time_s[-1])
    return DriveResult(
        goal_xy=(float(cfg.goal_xy[0]), float(cfg.goal_xy[1])),
        reached=reached,
        stopped=stopped,
        fell=fell,
        final_xy=final,
        final_error_m=float(error),
        time_s=end_s,
        time_to_reach_s=float(driver.end_s) if reached else None,
        path=path,
        roles=_role_spans(driver.tl, end_s),
        decisions=tuple(driver.decisions),
        origin=driver.origin,
        timeline=driver.tl,
        traj=traj,
    )


# ------------------------------------------------------------------ trials
def trial_robots(
    base: RobotParams, trials: int | None, seed: int, ranges: RandomiseConfig | None = None
) -> list[RobotParams]:
    """The robots of the trials: ``base`` alone for None, else trials 0..N-1 of key
    (seed, 0, 0) drawn and applied as ``evogait robustness`` and
    ``benchmarks/steering.py`` draw them (``robust.sampler.draws`` + ``apply``)."""
    if trials is None:
        return [base]
    return [apply_draw(base, v) for v in draws((seed, 0, 0), trials, ranges or RandomiseConfig())]


def drive_trials(
    gaits: GaitSet,
    robots: Sequence[RobotParams],
    cfg: DriveConfig,
    effects: Effects,
    num_workers: int = 1,
    progress_fn: Callable[[int, int], None] | None = None,
) -> list[DriveResult]:
    """``drive`` on every robot, on ``num_workers`` threads, results in robot order."""
    results: list[DriveResult] = []
    with ThreadPoolExecutor(max_workers=max(1, int(num_workers))) as pool:
        for result in pool.map(lambda robot: drive(gaits, robot, cfg, effects), robots):
            results.append(result)
            if progress_fn is not None:
                progress_fn(len(results), len(robots))
    return results


def summary(results: Sequence[DriveResult]) -> dict[str, Any]:
    """Reached count and fraction with its Wilson 95 % interval, the median time to
    reach (over the reached trials), the medians of the final and lateral errors (over
    all), and the falls."""
    n = len(results)
    if n == 0:
        raise ValueError("no results to summarise")
    k = sum(r.reached for r in results)
    lo, hi = wilson_interval(k, n)
    return {
        "trials": n,
        "reached": k,
        "reached_fraction": k / n,
        "reached_wilson_lo": lo,
        "reached_ci95": [lo, hi],
        "median_time_to_reach_s": quantiles([r.time_to_reach_s for r in results])["median"],
        "median_final_error_m": quantiles([r.final_error_m for r in results])["median"],
        "median_lateral_error_m": quantiles([r.lateral_error_m for r in results])["median"],
        "stopped": sum(r.stopped for r in results),
        "falls": sum(r.fell for r in results),
    }
