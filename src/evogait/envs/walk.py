"""``evogait/BioloidWalk-v1`` (and ``-v0``): the simulated Bioloid as a Gymnasium environment.

The same model, goal chain and fall rule as ``evogait simulate`` (``sim/rollout.py``):
the robot stands ``settle_s`` in its reset pose, then every control tick (24 ms, the
servos' ``control_period_s``) the policy sends one goal per servo. The goals pass the
chain of ``sim/servo.py`` (latency per servo, goal noise, whole ticks of the goal
register, zero offsets; ``envs.chain.ActionSchedule``) and the moving-speed limit
(``servo.command_profile``) to the servo actuators, one ``mj_step`` per physics step.
P is recorded every ``Scenario.record_dt`` (20 ms) from the start, as ``Simulator.run``
records it, and the episode terminates at the first recorded sample below the fall height
(``robot.pose.fall_limits``, ``metrics.fall_index``). The reward of a step is the change
of the ``[fitness]`` score (``fitness.fitness_of``) of the walk so far, so an episode's
return is the walk's fitness. ``episode_trajectory`` gives the episode as a
``Trajectory`` for ``metrics.compute_metrics``.

Its inputs are checked as the command line checks them (``InputError``, one line): mass and
moving speed by the bounds of ``evogait simulate --mass/--moving-speed``
(``evolve.simulate_options.SimulateOptions``), numbers by the CLI's ``Number`` parser, the
``[fitness]`` table as a config file's. A non-finite action raises ``InputError``; a
``step`` after the episode ended (or before the first ``reset``) raises ``ResetNeeded``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from evogait import units
from evogait.envs.actions import (
    ACTIONS,
    DEFAULT_ACTION_SCALE_RAD,
    MAX_ACTION_SCALE_RAD,
    ActionUnits,
)
from evogait.envs.chain import ActionSchedule
from evogait.envs.observation import observation_space, observe
from evogait.envs.options import (
    SOURCE,
    angles,
    fitness_config,
    number,
    robot_params,
    short,
    simulate_options,
)
from evogait.errors import InputError
from evogait.fitness import FitnessConfig, fitness_of
from evogait.metrics import compute_metrics
from evogait.robot import DEFAULT_ROBOT, pose
from evogait.robot.actuators import ctrl_of
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.robust.config import RandomiseConfig, resolve_ranges
from evogait.robust.sampler import variants
from evogait.sim.gyro import Gyro, gyro_columns
from evogait.sim.rollout import MAX_HEIGHT_M, MAX_SPEED_M_S, initial_states
from evogait.sim.scenario import Scenario
from evogait.sim.sensors import SensorLayout, trajectory_from_samples
from evogait.sim.servo import command_profile
from evogait.sim.trajectory import Trajectory

MAX_SETTLE_S = 10.0
"""Longest ``settle_s``: ten times the 1 s the robot needs to come to rest (a reset
simulates it: 4000 physics steps, about 0.4 s)."""
RESET_OPTIONS = ("init_pose",)
"""Keys ``reset(options=...)`` accepts."""
THROWN = "non-physical motion (the robot was thrown: interpenetrating links?)"
"""``Simulator.run``'s error for a rollout whose P flew (``rollout.MAX_SPEED_M_S``)."""
DEFAULT_DURATION_S = 10.0
"""Time limit of an episode in s of gait time (truncation)."""


class ResetNeeded(InputError, gym.error.ResetNeeded):  # noqa: N818 - Gymnasium's name
    """``step`` (or ``render``) before the first ``reset``, or ``step`` after the episode
    terminated or truncated: Gymnasium's ``ResetNeeded``, and an evogait ``InputError``."""


class _Hold:
    """A 'gait' standing in one pose: what ``initial_states`` places on the floor."""

    def __init__(self, pose_rad: np.ndarray):
        self.pose_rad = np.asarray(pose_rad, dtype=float)
        self.period_s = 1.0

    def joint_targets(self, time_s: np.ndarray) -> np.ndarray:
        return np.repeat(self.pose_rad[None], len(np.atleast_1d(time_s)), axis=0)


class BioloidWalkEnv(gym.Env):
    """Walk the simulated Bioloid: goals in, AX-12 readings out, ``[fitness]`` as reward.

    Observation (float32, 2 J + 8 values; J = 18 servos on the Type A, in the robot's
    servo order ``RobotSpec.servo_ids``):

    - ``[0, J)`` present position of each servo, whole ticks (0..1023) as its register
      reports it: the joint angle in ticks less the servo's zero offset.
    - ``[J, 2J)`` present speed, signed whole units of 0.111 rpm (-1023..1023), positive
      toward higher ticks.
    - ``[2J, 2J+4)`` torso orientation, the unit quaternion (w, x, y, z) of the torso in
      the world frame (``torso_quat`` sensor).
    - ``[2J+4, 2J+6)`` the GS-12 gyro, (pitch, roll) ADC counts 0..1023 (about 250 at
      rest; ``sim.gyro.Gyro``: filtered, saturated, noisy, one reading per tick).
    - ``[2J+6, 2J+8)`` foot contact, 1.0 when the (right, left) foot touches the floor.

    The readings are those of the last physics step of the tick (at most one physics step,
    2.5 ms, before the next goal is sent).

    Action: (J,) float32 goals, one of ``ACTIONS``:

    - 'offset' (``BioloidWalk-v1``'s default): -1..1 times ``action_scale_rad`` about the
      episode's reset pose, then clipped to the servos' limits; a zero action stands.
    - 'normalised' (``BioloidWalk-v0``'s and this class's default): -1..1 spans each
      servo's tick limits (``units.servo_range_rad``; 0 is the centre tick).
    - 'ticks': the goal-position register itself.

    Finite values outside the space are clipped to it. An action that is not J numbers,
    or holds a NaN or an infinity, raises ``InputError`` (one line naming the first bad
    element) and nothing is simulated. ``step`` before the first ``reset`` or after the
    episode terminated or truncated raises ``ResetNeeded`` (the simulation never runs
    past the episode's end; ``reset`` starts the next).

    Every argument is checked before anything is built: ``InputError``, one line naming
    it. Mass and moving speed by ``evogait simulate``'s bounds (0.1..10 kg, a whole
    0..1023), times and sizes by the command line's number parser (finite, within the
    bounds below), ``fitness`` as a config file's ``[fitness]`` table.

    Args:
      robot: a robot name (``evogait.robot.ROBOTS``), a robot .toml file (as
        ``--robot`` takes), or a ``RobotParams``.
      mass_kg: total mass, 0.1..10 kg (None: the robot's 'vrep' preset; checked, then
        ignored for ``RobotParams``).
      servo: servo model, a key of ``robot.params.SERVO_MODELS``.
      moving_speed: AX-12 moving-speed register of every servo, a whole 0..1023
        (0 = maximum).
      ranges: ``[randomise]`` ranges: None (the nominal robot at every reset),
        'default', 'field', a TOML/JSON file (``robust.config.resolve_ranges``) or a
        ``RandomiseConfig``; each reset then plays a new variant drawn from the
        environment's seeded generator.
      duration_s: time limit of an episode in s of gait time (truncation), 0.024..3600 s
        as ``simulate --duration``.
      settle_s: time the robot stands in the reset pose before the first action: one
        physics step (2.5 ms) .. ``MAX_SETTLE_S`` (10 s).
      control_period_s: the controller's tick in s, one physics step .. 1 s (None: the
        servo model's 24 ms; the step of ``Simulator.run`` for a gait is
        ``servo.control_period``).
      init_pose: the reset pose, J finite angles in rad, servo order, clipped to the
        servos' limits (None: the robot's ready pose).
      action: 'offset', 'normalised' or 'ticks' (``ACTIONS``).
      action_scale_rad: the offset of a full 'offset' action in rad, 0.001..pi
        (``DEFAULT_ACTION_SCALE_RAD``, 0.3).
      fitness: the ``[fitness]`` weights (a ``FitnessConfig`` or its dict).
      render_mode: None or 'rgb_array'.
      width, height: the rendered frame in pixels, whole numbers from 1 to the model's
        offscreen buffer (1280 x 720).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        robot: str | Path | RobotParams = DEFAULT_ROBOT,
        mass_kg: float | None = None,
        servo: str = "measured",
        moving_speed: int = 0,
        ranges: str | Path | RandomiseConfig | None = None,
        duration_s: float = DEFAULT_DURATION_S,
        settle_s: float = 1.0,
        control_period_s: float | None = None,
        init_pose: np.ndarray | None = None,
        action: str = "normalised",
        action_scale_rad: float = DEFAULT_ACTION_SCALE_RAD,
        fitness: FitnessConfig | dict | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ):
        # Every argument is checked before anything is built or simulated.
        opts = simulate_options(mass_kg=mass_kg, moving_speed=moving_speed, duration_s=duration_s)
        if duration_s is None:
            raise InputError(f"{SOURCE}: duration_s must be a number of s, got None")
        self.duration_s = float(opts.duration_s)
        if action not in ACTIONS:
            raise InputError(
                f"{SOURCE}: unknown action {short(action)}; choose one of: {', '.join(ACTIONS)}"
            )
        self.action_kind = action
        self.action_scale_rad = float(
            number("action_scale_rad", action_scale_rad, float, 1e-3, MAX_ACTION_SCALE_RAD)
        )
        self.weights = fitness_config(fitness)
        if render_mode not in (None, "rgb_array"):
            raise InputError(
                f"{SOURCE}: render_mode must be None or 'rgb_array', got {short(render_mode)}"
            )
        self.render_mode = render_mode
        if not (ranges is None or isinstance(ranges, (str, Path, RandomiseConfig))):
            raise InputError(
                f"{SOURCE}: ranges must be None, 'default', 'field', a file or a "
                f"RandomiseConfig, got {short(ranges)}"
            )
        self.base = robot_params(robot, mass_kg, servo, moving_speed)
        self.spec_robot = spec = self.base.spec
        dt = float(self.base.sim_dt)
        # A tick shorter than a physics step would own no physics step: the chain would
        # then ask for the goal of a tick not sent yet.
        period = self.base.servo.control_period_s if control_period_s is None else control_period_s
        self.control_step_s = float(number("control_period_s", period, float, dt, 1.0))
        settle = number("settle_s", settle_s, float, dt, MAX_SETTLE_S)
        # The frame must fit the model's offscreen buffer (checked before any GL call).
        built = build_model(self.base)
        max_w, max_h = int(built.vis.global_.offwidth), int(built.vis.global_.offheight)
        self.width = int(number("width", width, int, 1, max_w))
        self.height = int(number("height", height, int, 1, max_h))
        if isinstance(ranges, RandomiseConfig) or ranges is None:
            self.ranges = ranges
        else:
            self.ranges = resolve_ranges(None if ranges == "default" else ranges)
        # The recording and the fall rule of Simulator.run: its Scenario checks the times.
        try:
            self.scenario = Scenario(
                robot=self.base, num_cycles=1, duration_s=self.duration_s, settle_s=settle
            )
        except ValueError as exc:
            raise InputError(f"{SOURCE}: {exc}") from None

        self.ids = np.asarray(spec.servo_ids)
        self.lo_rad, self.hi_rad = units.servo_range_rad(robot=spec)
        self.lo_ticks, self.hi_ticks = units.tick_limits(robot=spec)
        self.init_pose = self._pose(init_pose, "init_pose")
        self.reset_pose = self.init_pose
        """The pose of the current episode (``reset(options={'init_pose': ...})``)."""
        self.units = ActionUnits(action, self.action_scale_rad, spec)
        self.action_space = self.units.space()
        self.observation_space = observation_space(spec)
        self._ended: str | None = None
        self._renderer = None
        self._view_model = self._view_data = None
        self._camera = None
        self.params: RobotParams | None = None

    # ---------------------------------------------------------------- actions
    def _pose(self, value: Any, name: str) -> np.ndarray:
        """A reset pose: None (the robot's ready pose) or J finite angles in rad, clipped
        to the servos' limits; ``InputError`` otherwise."""
        spec = self.spec_robot
        if value is None:
            value = pose.ready_pose_rad(spec)
        return np.clip(angles(value, spec.num_servos, name), self.lo_rad, self.hi_rad)

    def goal_rad(self, action: np.ndarray) -> np.ndarray:
        """(J,) goals in rad of an action (clipped to the action space, then, for 'offset',
        to the servos' limits).

        Raises:
          InputError: the action is not J numbers, or one is NaN or infinite (MuJoCo would
            otherwise zero the controls silently).
        """
        return self.units.goal_rad(action, self.reset_pose)

    def action_of(self, goal_rad: np.ndarray) -> np.ndarray:
        """The action (float64) that sends ``goal_rad`` (inverse of ``goal_rad``; an
        'offset' action is relative to the current episode's reset pose and may lie
        outside [-1, 1] for a goal farther than ``action_scale_rad``)."""
        return self.units.action_of(goal_rad, self.reset_pose)

    # ------------------------------------------------------------------ reset
    def _variant(self) -> RobotParams:
        if self.ranges is None:
            return self.base
        key = (int(self.np_random.integers(2**31)), 0, 0)
        return variants(key, 1, self.ranges, self.base)[0]

    def _reset_options(self, options: Mapping[str, Any] | None) -> np.ndarray:
        """The reset pose of ``options`` (checked before anything changes)."""
        if options is None:
            return self.init_pose
        if not isinstance(options, Mapping):
            raise InputError(f"{SOURCE}: reset options must be a dict, got {short(options)}")
        for key in options:
            if key not in RESET_OPTIONS:
                raise InputError(
                    f"{SOURCE}: unknown reset option {short(key)}; accepted: "
                    f"{', '.join(RESET_OPTIONS)}"
                )
        return self._pose(options.get("init_pose"), "options['init_pose']")

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: build the robot (a new variant with ``ranges``), stand it in
        the reset pose for ``settle_s``.

        Args:
          seed: seeds the environment's generator (the variants' draws).
          options: None, or ``{"init_pose": angles}``: this episode's reset pose (J angles
            in rad, servo order; None the constructor's ``init_pose``); the next reset
            without it goes back to the constructor's. An 'offset' action is relative to
            it. Other keys raise ``InputError``.

        Returns:
          (observation, info).
        """
        reset_pose = self._reset_options(options)
        super().reset(seed=seed)
        self.reset_pose = reset_pose
        self._ended = None
        self.params = params = self._variant()
        self.model = model = build_model(params)
        self.data = mujoco.MjData(model)
        self.dt = dt = float(model.opt.timestep)
        sc = self.scenario = replace(self.scenario, robot=params)
        self.settle_steps = int(round(sc.settle_s / dt))
        self.every = int(round(sc.record_dt / dt))
        self.gait_steps = int(round(self.duration_s / dt))
        self.total_steps = self.settle_steps + self.gait_steps + 1  # as Simulator.run
        self.chunk = int(round(sc.chunk_s / dt))
        self.z_fall_m, self.penalty_m = pose.fall_limits(model, params.spec)
        self.layout = SensorLayout(model, params.spec)
        try:
            self._gyro_cols = gyro_columns(model)
        except ValueError:
            self._gyro_cols = None
        self.gyro = Gyro(params.disturbance.seed, dt)
        self.schedule = ActionSchedule(
            params, self.control_step_s, self.reset_pose, -self.settle_steps * dt, self.duration_s
        )
        hold = _Hold(self.reset_pose)
        self._state = initial_states(model, [hold], params.spec, params)[0]
        mujoco.mj_resetData(model, self.data)
        mujoco.mj_setState(model, self.data, self._state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        qidx = pose.qpos_index(model, params.spec)
        self.command = self._state[None, 1 + qidx].copy()
        self.j = 0
        self.tick = 0
        self._last_p: np.ndarray | None = None
        self._rows: list[np.ndarray] = []
        self._targets: list[np.ndarray] = []
        self.fell = False
        self.error: str | None = None
        self._energy_j = 0.0
        self._abs_m = 0.0
        self._power_w: float | None = None
        self._score = 0.0
        self._sd = self.data.sensordata.copy()
        # The settle phase: physics steps before gait time 0.
        self._advance(self.settle_steps, np.full(self.spec_robot.num_servos, np.nan))
        return self._observation(), self._info()

    # ------------------------------------------------------------------- step
    def _advance(self, n: int, target: np.ndarray) -> None:
        """Simulate physics steps j .. j+n-1 (fewer if the rollout ends on the way)."""
        model, data, dt, lay = self.model, self.data, self.dt, self.layout
        steps = self.j + np.arange(n)
        t_gait = (np.minimum(steps, self.total_steps - 1) - self.settle_steps) * dt
        sent = self.schedule.goals(t_gait)
        cmd, self.command = command_profile(
            sent[None], self.command, self.params.servo.speed_limit_rad_s, dt
        )
        ctrl = ctrl_of(cmd[0])
        gyro_rows: list[np.ndarray] = []
        try:
            for r in range(n):
                j = int(steps[r])
                if j > 0 and j % self.chunk == 0:
                    # Simulator.run starts a new rollout here, from the full-physics state.
                    self._new_chunk()
                data.ctrl[:] = ctrl[r]
                mujoco.mj_step(model, data)
                sd = data.sensordata.copy()
                self.j = j + 1
                # Simulator.run's verdicts (rollout._finite_prefix, _physical_prefix).
                if not (
                    abs(data.time - self.j * dt) < 0.5 * dt
                    and np.isfinite(sd).all()
                    and np.isfinite(data.qpos).all()
                    and np.isfinite(data.qvel).all()
                ):
                    self.error = "unstable physics"
                    return
                p = sd[lay.p_pos]
                d = p - (p if self._last_p is None else self._last_p)
                if p[2] > MAX_HEIGHT_M or math.sqrt(float(d @ d)) / dt > MAX_SPEED_M_S:
                    self.error = THROWN
                    return
                if self._gyro_cols is not None:
                    gyro_rows.append(sd[self._gyro_cols])
                self._last_p = p
                self._sd = sd
                g = j - self.settle_steps
                if g >= 0 and g % self.every == 0 and j < self.total_steps:
                    self._record(sd, target)
                    if p[2] < self.z_fall_m:
                        self.fell = True
                        return
        finally:
            if gyro_rows:  # the gyro's filter, step by step (it never changes the physics)
                self.gyro.advance(np.array(gyro_rows))

    def _new_chunk(self) -> None:
        """What a new ``mujoco.rollout`` call does with a candidate's state."""
        # mujoco.rollout starts every rollout from mj_resetData plus the full-physics
        # state: the solver's warm start is cleared (its first step solves cold).
        state = np.empty(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(self.model, self.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)

    def _record(self, sd: np.ndarray, target: np.ndarray) -> None:
        """Keep a 20 ms sample; update the running energy and backwards sway."""
        lay = self.layout
        qvel = sd[lay.qvel]
        torque = sd[lay.force] - self.params.servo.damping_nms_per_rad * qvel
        power = float(np.abs(torque * qvel).sum())
        if self._rows:
            self._energy_j += 0.5 * (power + self._power_w) * self.every * self.dt
            step = sd[lay.p_pos][0] - self._rows[-1][lay.p_pos][0]
            self._abs_m += max(-step, 0.0)
        self._power_w = power
        self._rows.append(sd)
        self._targets.append(target)

    def _need_reset(self, what: str) -> None:
        if self.params is None:
            raise ResetNeeded(f"{SOURCE}: call reset() before {what}()")

    def step(self, action: np.ndarray):
        """Send one tick's goals and simulate the tick.

        Returns:
          (observation, reward, terminated, truncated, info), as Gymnasium's ``step``.

        Raises:
          ResetNeeded: before the first ``reset`` or after the episode terminated or
            truncated (the simulation does not go on past its end).
          InputError: an action that is not J finite numbers; nothing is simulated.
        """
        self._need_reset("step")
        if self._ended is not None:
            raise ResetNeeded(
                f"{SOURCE}: the episode has ended ({self._ended}); call reset() before step()"
            )
        goal = self.goal_rad(action)
        self.schedule.send(goal)
        # The physics steps of this tick: those whose gait time falls in tick k (the
        # chain's own tick arithmetic), so no servo asks for the next tick's goal.
        k = self.tick
        end = self.settle_steps + int((k + 1) * self.control_step_s / self.dt)
        while self._tick_of(end) <= k:
            end += 1
        while end > self.j and self._tick_of(end - 1) > k:
            end -= 1
        end = min(end, self.total_steps)
        self._advance(max(end - self.j, 0), goal)
        self.tick = k + 1
        terminated = self.fell or self.error is not None
        truncated = not terminated and self.j >= self.total_steps
        if terminated or truncated:
            self._ended = "terminated" if terminated else "truncated"
        score = self._fitness()
        reward = score - self._score
        self._score = score
        obs = self._observation()
        return obs, float(reward), bool(terminated), bool(truncated), self._info()

    def _tick_of(self, j: int) -> int:
        """The tick whose goal physics step j plays without latency."""
        t = (j - self.settle_steps) * self.dt
        return int(np.floor(t / self.control_step_s + 1e-9))

    # ---------------------------------------------------------------- outputs
    def _fitness(self) -> float:
        """``fitness_of`` the walk so far: the terms that accumulate along the walk."""
        if self.error is not None:
            return self._score - self.weights.fall * self.penalty_m
        if not self._rows:
            return 0.0
        lay = self.layout
        p0, p1 = self._rows[0][lay.p_pos], self._rows[-1][lay.p_pos]
        dx, dy = float(p1[0] - p0[0]), float(p1[1] - p0[1])
        m = {
            "unstable": False,
            "dx_m": dx,
            "dy_m": dy,
            "straightness_m": dx - abs(dy),
            "distance_m": float(np.hypot(dx, dy)),
            "fall_penalty_m": self.penalty_m if self.fell else 0.0,
            "abs_m": self._abs_m,
            "energy_j": self._energy_j,
            "play_s": self.duration_s,
            "zmp_error_m": None,
            "heading_change_deg": None,
        }
        f = fitness_of(m, 0.0, self.weights)
        return f if np.isfinite(f) else self._score

    def _observation(self) -> np.ndarray:
        gyro = self.gyro.read() if self._gyro_cols is not None else (0, 0)
        zero = self.schedule.zero_offset_ticks
        return observe(self._sd, self.layout, self.spec_robot, zero, gyro)

    def _info(self) -> dict[str, Any]:
        lay = self.layout
        p = self._sd[lay.p_pos]
        return {
            "time_s": (self.j - 1 - self.settle_steps) * self.dt,
            "p_pos": p.copy(),
            "fell": self.fell,
            "error": self.error,
            "fitness": self._score,
        }

    def episode_trajectory(self) -> Trajectory:
        """The episode so far as ``Simulator.run`` records a rollout (20 ms samples)."""
        self._need_reset("episode_trajectory")
        sd = np.array(self._rows) if self._rows else np.empty((0, self._sd.size))
        target = np.array(self._targets) if self._targets else np.empty((0, self.ids.size))
        traj = trajectory_from_samples(
            sd,
            target,
            self.layout,
            self.scenario,
            _Hold(self.reset_pose),
            self.error is not None,
            self.error,
            self.every * self.dt,
            self.j,
            float(self.gait_steps * self.dt),
        )
        return replace(traj, period_s=self.duration_s)

    def episode_metrics(self) -> dict[str, Any]:
        """``metrics.compute_metrics`` of ``episode_trajectory``."""
        return compute_metrics(self.episode_trajectory(), self.z_fall_m, self.penalty_m)

    # ----------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """The robot as the videos draw it (``robot.build.render_model``: the Bioloid meshes
        unless ``EVOGAIT_MESHES=0``), posed from the physics' ``qpos`` (the same layout:
        the meshes are visual-only geoms on the same bodies)."""
        if self.render_mode != "rgb_array":
            return None
        self._need_reset("render")
        from evogait.robot.build import render_model
        from evogait.viz import gl

        view = render_model(self.params)
        if self._renderer is None or self._view_model is not view:
            if self._renderer is not None:
                self._renderer.close()
            gl.select_backend()
            self._view_model, self._view_data = view, mujoco.MjData(view)
            self._renderer = gl.make_renderer(view, self.height, self.width)
            self._camera = mujoco.MjvCamera()
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._camera.azimuth, self._camera.elevation = 135.0, -12.0
            self._camera.distance = 0.85
        self._view_data.qpos[:] = self.data.qpos
        mujoco.mj_kinematics(self._view_model, self._view_data)
        p = self._sd[self.layout.p_pos]
        self._camera.lookat[:] = (p[0], p[1], 0.75 * pose.p_height_ready_m(self.model))
        self._renderer.update_scene(self._view_data, self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._view_model = self._view_data = None
