"""Simulate batches of gaits with ``mujoco.rollout`` on a reusable native thread pool.

The whole batch advances in chunks of ``Scenario.chunk_s``; between chunks, candidates
that fell (or went numerically unstable) leave the batch, the rest continue from their
exact state. Per candidate the controls are open loop: the goals the controller sends
(``servo.GoalSchedule``: control period, latency, ticks, noise), passed through the
AX-12 moving-speed limit (``servo.command_profile``) to the servo actuators
(``robot.actuators``). A gait that sets its own compliance slopes per servo plays on a
robot with those slopes.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Protocol

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from evogait.robot import get_robot, pose
from evogait.robot.actuators import ctrl_of
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.robot.spec import RobotSpec
from evogait.sim.scenario import Scenario
from evogait.sim.sensors import SensorLayout, trajectory_from_samples
from evogait.sim.servo import GoalSchedule, command_profile
from evogait.sim.trajectory import Trajectory

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
MAX_HEIGHT_M = 1.0
"""Highest the tracked point P may rise: the Type A stands about 0.3 m tall and its
servos cannot throw it higher. A pose whose links interpenetrate (a random first pose
can cross the legs through each other) is expelled by the contact solver and flies;
such a rollout is non-physical and scored as unstable physics."""
MAX_SPEED_M_S = 5.0
"""Fastest P may move between physics steps: twice free fall from the robot's height,
ten times anything a walk or a fall of the robot reaches."""


ChunkHook = Callable[..., bool]
"""``on_chunk(index, t_gait_s, p_pos, torso_quat[, sensors]) -> stop`` of ``Simulator.run``."""


class GaitLike(Protocol):
    """What the simulator needs of a gait (``evogait.gait.Gait`` satisfies it)."""

    period_s: float

    def joint_targets(self, time_s: np.ndarray) -> np.ndarray: ...


class Simulator:
    """Plays gaits on a scenario; keeps a compiled model and a native thread pool.

    Example:
      >>> from evogait.gait import load_gait
      >>> with Simulator(num_threads=2) as sim:
      ...     (traj,) = sim.run([load_gait("original")], Scenario(num_cycles=1))
      >>> traj.p_pos.shape[1]
      3
    """

    def __init__(self, num_threads: int | None = None):
        """Args:
        num_threads: native threads for the rollouts; None = one per CPU core, 0 or 1 =
          run on the calling thread.
        """
        n = (os.cpu_count() or 1) if num_threads is None else num_threads
        self.num_threads = max(int(n), 1)
        self._pool = mj_rollout.Rollout(nthread=self.num_threads if self.num_threads > 1 else 0)
        # id(model) -> (model, its data per thread); the model is held so that its id
        # cannot be reused by another while the entry exists.
        self._datas: dict[int, tuple[mujoco.MjModel, list[mujoco.MjData]]] = {}

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def _data_for(self, model: mujoco.MjModel) -> list[mujoco.MjData]:
        key = id(model)
        if key not in self._datas:
            self._datas[key] = (model, [mujoco.MjData(model) for _ in range(self.num_threads)])
        return self._datas[key][1]

    def run(
        self,
        gaits: Sequence[GaitLike],
        scenario: Scenario,
        on_chunk: ChunkHook | None = None,
        chunk_sensors: Sequence[str] = (),
    ) -> list[Trajectory]:
        """Simulate each gait for ``scenario.num_cycles`` cycles (or ``scenario.duration_s``
        seconds) from standing in its first pose.

        Args:
          gaits: the batch; each needs ``period_s`` and ``joint_targets(time_s) ->
            (n, num_servos)``; a gait naming its ``robot`` must share the scenario
            robot's servos.
          scenario: robot, servo, floor and recording settings.
          on_chunk: closed loop (``evogait drive``): called after every chunk of
            ``scenario.chunk_s`` of each candidate still playing, as
            ``on_chunk(index, t_gait_s, p_pos, torso_quat)`` with the last step's tracked
            point P (x, y, z) and torso quaternion (w, x, y, z); it may add to that
            candidate's gait (a ``steer.Timeline``) the times after the next chunk's, and
            returns True to end the candidate's rollout there. None: open loop.
          chunk_sensors: names of model sensors whose value at every physics step of
            the chunk on_chunk also receives, as a fifth argument ``{name: (n, dim)}``
            in step order, the last row at ``t_gait_s`` (the gyro of ``evogait.balance``).

        Returns:
          One Trajectory per gait, in order, sampled every ``scenario.record_dt`` from the
          gait's start. A candidate that fell ends a little after its fall when
          ``scenario.stop_on_fall``; one that went numerically unstable is flagged and
          truncated at its last finite sample.
        """
        if self._pool is None:
            raise RuntimeError("simulator is closed")
        robot = scenario.robot.spec
        gaits = list(gaits)
        _check_robot(gaits, robot)
        groups: dict[RobotParams, list[int]] = {}
        for i, gait in enumerate(gaits):
            groups.setdefault(_robot_for(gait, scenario.robot), []).append(i)
        out: list[Trajectory | None] = [None] * len(gaits)
        for params, idx in groups.items():
            model = build_model(params)
            sc = replace(scenario, robot=params)
            hook = None
            if on_chunk is not None:
                hook = lambda k, *a, idx=idx: on_chunk(idx[k], *a)  # noqa: E731
            trajs = _simulate(
                model,
                robot,
                self._pool,
                self._data_for(model),
                [gaits[i] for i in idx],
                sc,
                hook,
                chunk_sensors,
            )
            for i, traj in zip(idx, trajs, strict=True):
                out[i] = traj
        return out  # type: ignore[return-value]

    def run_variants(
        self, gaits: Sequence[GaitLike], scenario: Scenario, robots: Sequence[RobotParams]
    ) -> list[list[Trajectory]]:
        """Every gait on every robot of ``robots`` (robust evaluation): [robot][gait].

        The variants are new models on every call, so they run on a simulator of their
        own, whose data go with it (the thread count never changes a result).
        """
        with Simulator(self.num_threads) as sim:
            return [sim.run(gaits, replace(scenario, robot=robot)) for robot in robots]


class Simulates(Protocol):
    """What evaluation needs of a simulator: ``Simulator`` or ``warp_rollout.WarpSimulator``."""

    def run(self, gaits: Sequence[GaitLike], scenario: Scenario) -> list[Trajectory]: ...

    def run_variants(
        self, gaits: Sequence[GaitLike], scenario: Scenario, robots: Sequence[RobotParams]
    ) -> list[list[Trajectory]]: ...


def simulate(
    gaits: Sequence[GaitLike], scenario: Scenario | None = None, num_threads: int | None = None
) -> list[Trajectory]:
    """One-off convenience wrapper around ``Simulator.run``."""
    with Simulator(num_threads) as sim:
        return sim.run(gaits, scenario or Scenario())


def _robot_for(gait: GaitLike, params: RobotParams) -> RobotParams:
    """``params`` with the gait's own compliance slopes per servo ID, if it has any."""
    slopes = getattr(gait, "compliance", None)
    if not slopes:
        return params
    joint = tuple(sorted((int(i), int(v)) for i, v in dict(slopes).items()))
    return replace(params, servo=replace(params.servo, joint_slopes=joint))


def _check_robot(gaits: Sequence[GaitLike], robot: RobotSpec) -> None:
    """Refuse (one line) a gait written for a robot whose servos differ from ``robot``'s."""
    for index, gait in enumerate(gaits):
        name = getattr(gait, "robot", None)
        if name is not None and not get_robot(name).shares_servos(robot):
            raise ValueError(
                f"gait {index} is for robot {name}, whose servos differ from {robot.name}'s"
            )


def initial_states(
    model: mujoco.MjModel,
    gaits: Sequence[GaitLike],
    robot: RobotSpec | None = None,
    params: RobotParams | None = None,
) -> np.ndarray:
    """(nbatch, nstate) full-physics states: each gait's first pose standing on the floor.

    With ``params.disturbance.init_pose_noise_rad`` > 0 every joint starts off that pose
    by a uniform draw of ``default_rng([seed, 0])`` (the same for every gait of a batch).
    """
    data = mujoco.MjData(model)
    out = np.empty((len(gaits), mujoco.mj_stateSize(model, _STATE_SPEC)))
    noise = 0.0
    if params is not None and params.disturbance.init_pose_noise_rad > 0:
        d = params.disturbance
        rng = np.random.default_rng([int(d.seed), 0])
        noise = rng.uniform(-d.init_pose_noise_rad, d.init_pose_noise_rad, params.spec.num_servos)
    for i, gait in enumerate(gaits):
        mujoco.mj_resetData(model, data)
        first = gait.joint_targets(np.zeros(1))[0] + noise
        data.qpos[:] = pose.place_on_floor(model, first, robot)
        mujoco.mj_getState(model, data, out[i], _STATE_SPEC)
    return out


def _simulate(
    model: mujoco.MjModel,
    robot: RobotSpec,
    pool: mj_rollout.Rollout,
    datas: list[mujoco.MjData],
    gaits: list[GaitLike],
    sc: Scenario,
    on_chunk: ChunkHook | None = None,
    chunk_sensors: Sequence[str] = (),
) -> list[Trajectory]:
    nb = len(gaits)
    if nb == 0:
        return []
    dt = model.opt.timestep
    settle_steps = int(round(sc.settle_s / dt))
    every = int(round(sc.record_dt / dt))
    periods = np.array([float(g.period_s) for g in gaits])
    if sc.duration_s is None:
        gait_steps = np.round(sc.num_cycles * periods / dt).astype(int)
    else:  # a fixed time for every gait, whatever its period
        gait_steps = np.full(nb, int(round(sc.duration_s / dt)))
    # Step j applies the controls of time j*dt and its sensors describe that instant;
    # gait time is (j - settle_steps) * dt. One extra step records the end of the last cycle.
    total_steps = settle_steps + gait_steps + 1
    chunk = int(round(sc.chunk_s / dt))
    z_fall, _ = pose.fall_limits(model, robot)
    speed = sc.robot.servo.speed_limit_rad_s
    layout = SensorLayout(model, robot)
    extra_cols = {name: layout.cols(name) for name in chunk_sensors}
    num_servos = robot.num_servos

    state = initial_states(model, gaits, robot, sc.robot)
    qidx = pose.qpos_index(model, robot)
    command = state[:, 1 + qidx].copy()  # speed-limited command starts at the initial pose
    schedules = [
        GoalSchedule(g, sc.robot, -settle_steps * dt, gait_steps[i] * dt)
        for i, g in enumerate(gaits)
    ]
    records: list[list[np.ndarray]] = [[] for _ in range(nb)]
    step_feet: list[list[np.ndarray]] = [[] for _ in range(nb)]  # the walk check's record
    step_height: list[list[np.ndarray]] = [[] for _ in range(nb)]
    targets: list[list[np.ndarray]] = [[] for _ in range(nb)]
    active = np.ones(nb, dtype=bool)
    unstable = np.zeros(nb, dtype=bool)
    errors: list[str | None] = [None] * nb
    sim_steps = np.zeros(nb, dtype=int)
    last_p: list[np.ndarray | None] = [None] * nb  # P at the end of the previous chunk
    j0 = 0
    while active.any():
        ids = np.flatnonzero(active)
        n = int(min(chunk, (total_steps[ids] - j0).max()))
        steps = j0 + np.arange(n)
        goal = np.empty((len(ids), n, num_servos))
        sent = np.empty_like(goal)
        for row, i in enumerate(ids):
            t_gait = (np.minimum(steps, total_steps[i] - 1) - settle_steps) * dt
            goal[row] = gaits[i].joint_targets(np.maximum(t_gait, 0.0))
            sent[row] = schedules[i].goals(t_gait)
        cmd, command[ids] = command_profile(sent, command[ids], speed, dt)
        out_state, sensordata = pool.rollout(
            model,
            datas,
            state[ids],
            ctrl_of(cmd),
            nstep=n,
            control_spec=mujoco.mjtState.mjSTATE_CTRL.value,
        )
        sim_steps[ids] += n
        for row, i in enumerate(ids):
            ok_rows = _finite_prefix(out_state[row], sensordata[row], j0, dt)
            flew = _physical_prefix(sensordata[row][:ok_rows, layout.p_pos], last_p[i], dt)
            keep = steps < total_steps[i]
            rec = keep & (steps >= settle_steps) & ((steps - settle_steps) % every == 0)
            rec[min(ok_rows, flew) :] = False
            records[i].append(sensordata[row][rec])
            played = keep & (steps >= settle_steps)
            played[min(ok_rows, flew) :] = False
            feet, height = layout.step_record(sensordata[row], played)
            step_feet[i].append(feet)
            step_height[i].append(height)
            targets[i].append(goal[row][rec])
            if ok_rows < n:  # diverged (it may have flown on the way: same verdict)
                unstable[i], errors[i], active[i] = True, "unstable physics", False
                continue
            if flew < ok_rows:
                why = "non-physical motion (the robot was thrown: interpenetrating links?)"
                unstable[i], errors[i], active[i] = True, why, False
                continue
            last_p[i] = sensordata[row][n - 1, layout.p_pos]
            state[i] = out_state[row, -1]
            done = j0 + n >= total_steps[i]
            if sc.stop_on_fall and rec.any():
                z = sensordata[row][rec][:, layout.p_pos][:, 2]
                done = done or bool((z < z_fall).any())
            if on_chunk is not None and not done:
                last = sensordata[row][n - 1]
                t_last = (j0 + n - 1 - settle_steps) * dt
                args = (i, t_last, last[layout.p_pos], last[layout.torso_quat])
                if extra_cols:
                    args += ({k: sensordata[row][:, c] for k, c in extra_cols.items()},)
                done = bool(on_chunk(*args))
            if done:
                active[i] = False
        j0 += n
    return [
        trajectory_from_samples(
            np.concatenate(records[i]),
            np.concatenate(targets[i]),
            layout,
            sc,
            gaits[i],
            bool(unstable[i]),
            errors[i],
            every * dt,
            int(sim_steps[i]),
            float(gait_steps[i] * dt),
            (np.concatenate(step_feet[i]), np.concatenate(step_height[i]), dt),
        )
        for i in range(nb)
    ]


def _physical_prefix(p: np.ndarray, before: np.ndarray | None, dt: float) -> int:
    """Number of leading steps in which P stays below ``MAX_HEIGHT_M`` and moves slower
    than ``MAX_SPEED_M_S`` (``before``: P one step earlier, None at the start)."""
    if not len(p):
        return 0
    prev = np.vstack([p[:1] if before is None else before[None], p[:-1]])
    speed = np.linalg.norm(p - prev, axis=1) / dt
    bad = np.flatnonzero((p[:, 2] > MAX_HEIGHT_M) | (speed > MAX_SPEED_M_S))
    return int(bad[0]) if bad.size else len(p)


def _finite_prefix(states: np.ndarray, sensordata: np.ndarray, j0: int, dt: float) -> int:
    """Number of leading steps whose state is finite and whose time advanced.

    ``mujoco.rollout`` repeats the last state once a rollout diverges (MuJoCo resets a
    simulation whose accelerations blow up), so non-increasing time marks instability.
    """
    expected = (j0 + 1 + np.arange(states.shape[0])) * dt
    good = np.abs(states[:, 0] - expected) < 0.5 * dt  # False for NaN time too
    if good.all() and np.isfinite(states[-1]).all() and np.isfinite(sensordata).all():
        return states.shape[0]
    good &= np.isfinite(states).all(axis=1) & np.isfinite(sensordata).all(axis=1)
    bad = np.flatnonzero(~good)
    return int(bad[0]) if bad.size else states.shape[0]
