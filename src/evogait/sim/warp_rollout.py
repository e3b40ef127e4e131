"""Simulate batches of gaits as one batch of MuJoCo Warp worlds (GPU, or Warp's CPU device).

The same open-loop chain as ``sim.rollout`` (the CPU reference), moved onto the device:
every (gait, robot variant) pair is one world of a single ``mujoco_warp`` model whose
per-world fields (masses, inertias, friction, servo gains and limits, damping,
armature, gravity) are batched model arrays taken from each variant's host-compiled
model. Per physics step, three small kernels around ``mujoco_warp.step``:

  control  the goal the controller sends at that step (host-sampled once per
           controller tick: control period, latency, noise, ticks), through the
           moving-speed limit, to the servo's three actuators;
  record   a sensor row every ``record_dt`` after the settle phase, the fall test
           (P below the fall height at a recorded sample), and the stability tests
           (finite state, P below ``MAX_HEIGHT_M`` and slower than ``MAX_SPEED_M_S``,
           no contact-buffer overflow before a fall);
  tick     the device step counter.

A world that fell or went unstable stops at the end of its chunk (``Scenario.chunk_s``),
as on the CPU; it keeps stepping (masked, nothing recorded) while others go on, and the
host stops when every world is done, reading one flag per world per chunk. On CUDA a
block of steps is captured once as a graph and replayed. Only the recorded rows come
back, and ``sim.sensors.trajectory_from_samples`` turns them into the same ``Trajectory`` the CPU
backend gives, so scoring is shared.

Warp works in float32 and its solver is not CPU MuJoCo's, so results are close to, not
bit-identical with, the CPU backends (the contract: ``benchmarks/warp_agreement.py``).
With ``opt.deterministic`` on, a batch gives the same result every time on one device.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import replace

import mujoco
import mujoco_warp as mjw
import numpy as np
import warp as wp

from evogait.robot import pose
from evogait.robot.build import build_model
from evogait.robot.params import RobotParams
from evogait.sim.rollout import (
    MAX_HEIGHT_M,
    MAX_SPEED_M_S,
    GaitLike,
    _check_robot,
    _robot_for,
    initial_states,
)
from evogait.sim.scenario import Scenario
from evogait.sim.sensors import SensorLayout, trajectory_from_samples
from evogait.sim.servo import GoalSchedule
from evogait.sim.trajectory import Trajectory

wp.config.log_level = wp.LOG_ERROR  # before Warp initialises: no banner, no module log

NCONMAX = 32
"""Contacts per world (``put_data``; Warp pools them: nworld x NCONMAX in all). 16 robots
falling and lying on the floor at 1.7 kg had at most 62 contacts together on Warp (8 per
robot on CPU MuJoCo); an interpenetrating first pose has far more, and an overflow
before a fall is scored as unstable physics."""
NJMAX = 128
"""Constraint rows per world: 18 frictionloss rows, joint limits, 4 rows per contact
(at most 46 in those 16 falls; 50 on CPU MuJoCo). Fewer rows: a faster dense solver."""
IGNORED_FIELDS = frozenset({"dof_length"})
"""Model fields a variant changes that Warp cannot batch and never reads (sleeping only)."""

_OK, _UNSTABLE, _THROWN, _OVERFLOW = (wp.constant(i) for i in range(4))
_MAX_HEIGHT = wp.constant(MAX_HEIGHT_M)
_MAX_SPEED = wp.constant(MAX_SPEED_M_S)
_ERRORS = {
    1: "unstable physics",
    2: "non-physical motion (the robot was thrown: interpenetrating links?)",
    3: "unstable physics (contact buffer overflow on the GPU model)",
}


@wp.kernel
def _control(
    step: wp.array(dtype=wp.int32),
    total: wp.array(dtype=wp.int32),
    row: wp.array2d(dtype=wp.int32),
    table: wp.array3d(dtype=wp.float64),
    vstep: wp.array(dtype=wp.float64),
    cmd: wp.array2d(dtype=wp.float64),
    ctrl: wp.array2d(dtype=wp.float32),
    nservo: int,
):
    """Goal of this step through the moving-speed limit to the three actuators (as
    ``servo.command_profile`` and ``actuators.ctrl_of``, in float64)."""
    w, s = wp.tid()
    j = wp.min(step[0], total[w] - 1)
    goal = table[w, row[w, j], s]
    v = vstep[w]
    c = goal
    if v < wp.float64(1.0e30):
        c = cmd[w, s] + wp.clamp(goal - cmd[w, s], -v, v)
    cmd[w, s] = c
    c32 = wp.float32(c)
    ctrl[w, s] = c32
    ctrl[w, s + nservo] = c32
    ctrl[w, s + 2 * nservo] = c32


@wp.kernel
def _record(
    step: wp.array(dtype=wp.int32),
    total: wp.array(dtype=wp.int32),
    z_fall: wp.array(dtype=wp.float32),
    settle: int,
    every: int,
    chunk: int,
    stop_on_fall: int,
    p_col: int,
    dt: float,
    qpos: wp.array2d(dtype=wp.float32),
    qvel: wp.array2d(dtype=wp.float32),
    sensordata: wp.array2d(dtype=wp.float32),
    overflow: wp.array(dtype=wp.int32),
    p_prev: wp.array(dtype=wp.vec3),
    status: wp.array(dtype=wp.int32),
    fell: wp.array(dtype=wp.int32),
    done: wp.array(dtype=wp.int32),
    steps_run: wp.array(dtype=wp.int32),
    nrec: wp.array(dtype=wp.int32),
    rec: wp.array3d(dtype=wp.float32),
):
    """After a step: stability and fall tests, a recorded sensor row, the world's end."""
    w = wp.tid()
    if done[w] != 0:
        return
    j = step[0]
    steps_run[w] = steps_run[w] + 1
    if status[w] == _OK:
        finite = int(1)  # noqa: UP018 - a dynamic variable in Warp
        for i in range(qpos.shape[1]):
            if not wp.isfinite(qpos[w, i]):
                finite = 0
        for i in range(qvel.shape[1]):
            if not wp.isfinite(qvel[w, i]):
                finite = 0
        for i in range(sensordata.shape[1]):
            if not wp.isfinite(sensordata[w, i]):
                finite = 0
        p = wp.vec3(sensordata[w, p_col], sensordata[w, p_col + 1], sensordata[w, p_col + 2])
        if finite == 0:
            status[w] = _UNSTABLE
        elif overflow[w] != 0 and fell[w] == 0:
            status[w] = _OVERFLOW
        else:
            speed = float(0.0)  # noqa: UP018 - a dynamic variable in Warp
            if j > 0:
                speed = wp.length(p - p_prev[w]) / dt
            if p[2] > _MAX_HEIGHT or speed > _MAX_SPEED:
                status[w] = _THROWN
        p_prev[w] = p
        if status[w] == _OK and j < total[w] and j >= settle and (j - settle) % every == 0:
            r = nrec[w]
            for i in range(sensordata.shape[1]):
                rec[w, r, i] = sensordata[w, i]
            nrec[w] = r + 1
            if p[2] < z_fall[w]:
                fell[w] = 1
    end = j + 1 >= total[w]
    stop = end or status[w] != _OK or (stop_on_fall != 0 and fell[w] != 0)
    if stop and ((j + 1) % chunk == 0 or end):
        done[w] = 1


@wp.kernel
def _tick(step: wp.array(dtype=wp.int32)):
    step[0] = step[0] + 1


def _batchable() -> tuple[set[str], set[str]]:
    """Names of the Model and Option array fields Warp can hold per world."""

    def names(cls) -> set[str]:
        out = set()
        for f in dataclasses.fields(cls):
            shape = getattr(f.type, "shape", None)
            if shape and shape[0] == "*":
                out.add(f.name)
        return out

    return names(mjw.Model), names(mjw.Option)


def _differing(models: list[mujoco.MjModel], opt: bool = False) -> list[str]:
    """Names of the host arrays (of ``opt`` with ``opt``) whose value differs between
    ``models``."""
    objs = [m.opt if opt else m for m in models]
    out = []
    for name in dir(objs[0]):
        first = getattr(objs[0], name, None)
        if isinstance(first, np.ndarray) and any(
            not np.array_equal(first, np.asarray(getattr(o, name))) for o in objs[1:]
        ):
            out.append(name)
    return out


def put_batched_model(models: list[mujoco.MjModel], index: np.ndarray) -> mjw.Model:
    """One Warp model for ``len(index)`` worlds, world w a copy of ``models[index[w]]``.

    The models must share their structure (sizes, geometry types, collision masks);
    every field they differ in must be one Warp holds per world, or one it never reads
    (``IGNORED_FIELDS``), else this raises ValueError naming it.
    """
    model_names, opt_names = _batchable()
    differ = _differing(models) if len(models) > 1 else []
    opts = [n for n in _differing(models, opt=True) if n in opt_names] if len(models) > 1 else []
    fields = [n for n in differ if n in model_names]
    warp_fields = {f.name for f in dataclasses.fields(mjw.Model)}
    fixed = [n for n in differ if n in warp_fields - model_names - IGNORED_FIELDS]
    if fixed:
        raise ValueError(f"robot variants differ in fields Warp cannot batch: {fixed}")
    nworld = len(index)
    m = mjw.put_model(models[0], batch_sizes={f: nworld for f in fields})
    for name in fields:
        arr = getattr(m, name)
        now = arr.numpy()
        mine = np.asarray(getattr(models[0], name)).reshape(now.shape[1:])
        if not np.allclose(now[0], mine, rtol=1e-6, atol=0.0):  # put_model transforms it
            raise ValueError(f"Warp stores model field {name} transformed; cannot batch it")
        host = np.stack([np.asarray(getattr(models[k], name)) for k in index])
        arr.assign(host.reshape(now.shape).astype(now.dtype))
    for name in opts:
        old = getattr(m.opt, name)
        shape = old.numpy().shape[1:]
        host = np.stack([np.asarray(getattr(models[k].opt, name)) for k in index])
        setattr(m.opt, name, wp.array(host.reshape((nworld, *shape)), dtype=old.dtype))
    m.opt.deterministic = int(mjw.DeterminismType.ALL)
    m.opt.warn_overflow = 0
    return m


@dataclasses.dataclass
class _World:
    gait: GaitLike
    params: RobotParams


class WarpSimulator:
    """Plays gaits on robots as one batch of Warp worlds per model structure.

    Example:
      >>> from evogait.gait import load_gait
      >>> sim = WarpSimulator("cpu")
      >>> (traj,) = sim.run([load_gait("original")], Scenario(num_cycles=1))
      >>> traj.p_pos.shape[1]
      3
    """

    def __init__(self, device: str | None = None, capture: bool = True):
        """Args:
        device: a Warp device ("cpu", "cuda:0"); None: Warp's preferred one (the
          first GPU if there is one).
        capture: replay blocks of steps as a captured graph (False: launch each
          kernel from Python; the same result, slower).
        """
        self.device = wp.get_device(device) if device else wp.get_preferred_device()
        self.capture = capture
        if device is None and not self.device.is_cuda:
            warnings.warn(
                "warp: no GPU found, running on Warp's CPU device (several times slower than "
                "the threads backend; for checks only)",
                stacklevel=2,
            )

    def close(self) -> None:
        pass

    def __enter__(self) -> WarpSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, gaits: Sequence[GaitLike], scenario: Scenario) -> list[Trajectory]:
        """``sim.rollout.Simulator.run`` on the device (same arguments and output)."""
        return self.run_variants(gaits, scenario, [scenario.robot])[0]

    def run_variants(
        self, gaits: Sequence[GaitLike], scenario: Scenario, robots: Sequence[RobotParams]
    ) -> list[list[Trajectory]]:
        """Every gait on every robot, all in one batch: [robot][gait] trajectories."""
        gaits = list(gaits)
        worlds = []
        for robot in robots:
            _check_robot(gaits, robot.spec)
            worlds += [_World(g, _robot_for(g, robot)) for g in gaits]
        groups: dict[tuple, list[int]] = {}
        models = {w.params: build_model(w.params) for w in worlds}
        for i, w in enumerate(worlds):
            groups.setdefault(_structure(models[w.params]), []).append(i)
        out: list[Trajectory | None] = [None] * len(worlds)
        with wp.ScopedDevice(self.device):
            for idx in groups.values():
                trajs = self._simulate([worlds[i] for i in idx], models, scenario)
                for i, traj in zip(idx, trajs, strict=True):
                    out[i] = traj
        n = len(gaits)
        return [out[k * n : (k + 1) * n] for k in range(len(robots))]  # type: ignore[misc]

    def _simulate(
        self, worlds: list[_World], models: dict[RobotParams, mujoco.MjModel], sc: Scenario
    ) -> list[Trajectory]:
        nworld = len(worlds)
        uniq = list(dict.fromkeys(w.params for w in worlds))
        host = [models[p] for p in uniq]
        where = {p: k for k, p in enumerate(uniq)}
        index = np.array([where[w.params] for w in worlds])
        mjm = host[0]
        dt = float(mjm.opt.timestep)
        settle = int(round(sc.settle_s / dt))
        every = int(round(sc.record_dt / dt))
        chunk = int(round(sc.chunk_s / dt))
        layout = SensorLayout(mjm, sc.robot.spec)
        nservo = sc.robot.spec.num_servos
        h = _host_inputs(worlds, host, index, models, sc, settle, every)
        total, qpos0, qvel0, qidx = h.total, h.qpos0, h.qvel0, h.qidx
        max_rec = int((total.max() - 1 - settle) // every + 1)

        # Device.
        m = put_batched_model(host, index)
        d = mjw.put_data(mjm, mujoco.MjData(mjm), nworld=nworld, nconmax=NCONMAX, njmax=NJMAX)
        a = {
            "step": wp.zeros(1, dtype=wp.int32),
            "total": wp.array(total.astype(np.int32), dtype=wp.int32),
            "row": wp.array(h.rows, dtype=wp.int32),
            "table": wp.array(h.table, dtype=wp.float64),
            "vstep": wp.array(h.vstep, dtype=wp.float64),
            "cmd": wp.zeros((nworld, nservo), dtype=wp.float64),
            "z_fall": wp.array(h.z_fall.astype(np.float32), dtype=wp.float32),
            "p_prev": wp.zeros(nworld, dtype=wp.vec3),
            "status": wp.zeros(nworld, dtype=wp.int32),
            "fell": wp.zeros(nworld, dtype=wp.int32),
            "done": wp.zeros(nworld, dtype=wp.int32),
            "steps_run": wp.zeros(nworld, dtype=wp.int32),
            "nrec": wp.zeros(nworld, dtype=wp.int32),
            "rec": wp.zeros((nworld, max_rec, mjm.nsensordata), dtype=wp.float32),
        }
        _reset(a, d, qpos0, qvel0, qidx)  # the first state

        def one_step() -> None:
            wp.launch(
                _control,
                dim=(nworld, nservo),
                inputs=[a["step"], a["total"], a["row"], a["table"], a["vstep"], a["cmd"],
                        d.ctrl, nservo],
            )  # fmt: skip
            mjw.step(m, d)
            wp.launch(
                _record,
                dim=nworld,
                inputs=[a["step"], a["total"], a["z_fall"], settle, every, chunk,
                        int(sc.stop_on_fall), layout.p_pos.start, dt, d.qpos, d.qvel,
                        d.sensordata, d.overflow, a["p_prev"], a["status"], a["fell"],
                        a["done"], a["steps_run"], a["nrec"], a["rec"]],
            )  # fmt: skip
            wp.launch(_tick, dim=1, inputs=[a["step"]])

        block = every if chunk % every == 0 else 1
        graph = None
        if self.capture:
            one_step()  # compile every kernel before the capture
            wp.synchronize_device(self.device)
            _reset(a, d, qpos0, qvel0, qidx)
            with wp.ScopedCapture(device=self.device) as capture:
                for _ in range(block):
                    one_step()
            graph = capture.graph
        j = 0
        while j < int(total.max()):
            n = min(chunk, int(total.max()) - j)
            if graph is not None and n % block == 0:
                for _ in range(n // block):
                    wp.capture_launch(graph)
            else:
                for _ in range(n):
                    one_step()
            j += n
            if a["done"].numpy().all():
                break

        status = a["status"].numpy()
        nrec = a["nrec"].numpy()
        steps_run = a["steps_run"].numpy()
        rec = a["rec"].numpy()  # float32: a big batch's rows would double as float64
        return [
            trajectory_from_samples(
                rec[i, : nrec[i]].astype(float),
                h.targets[i][: nrec[i]],
                layout,
                replace(sc, robot=w.params),
                w.gait,
                bool(status[i] != 0),
                _ERRORS.get(int(status[i])),
                every * dt,
                int(steps_run[i]),
                float(h.gait_steps[i] * dt),
            )
            for i, w in enumerate(worlds)
        ]


@dataclasses.dataclass
class _HostInputs:
    """What the host computes once per batch before the device runs it."""

    gait_steps: np.ndarray  # (nworld,) physics steps of each gait's play
    total: np.ndarray  # (nworld,) steps in all: settle, play, one to record the end
    qpos0: np.ndarray  # (nworld, nq) first state: the gait's first pose on the floor
    qvel0: np.ndarray  # (nworld, nv)
    qidx: np.ndarray  # qpos address of each servo joint
    table: np.ndarray  # (nworld, ticks, nservo) goal of each controller tick in rad
    rows: np.ndarray  # (nworld, max total) the tick row each physics step acts on
    vstep: np.ndarray  # (nworld,) moving-speed limit per step in rad (inf: none)
    z_fall: np.ndarray  # (nworld,) fall height of P in m
    targets: list[np.ndarray]  # per world: the raw gait targets at the recorded samples


def _host_inputs(worlds, host, index, models, sc: Scenario, settle: int, every: int):
    """First states, goals per controller tick, and raw targets at the samples."""
    nworld, mjm, robot = len(worlds), host[0], sc.robot.spec
    dt = float(mjm.opt.timestep)
    periods = np.array([float(w.gait.period_s) for w in worlds])
    if sc.duration_s is None:
        gait_steps = np.round(sc.num_cycles * periods / dt).astype(int)
    else:
        gait_steps = np.full(nworld, int(round(sc.duration_s / dt)))
    total = settle + gait_steps + 1
    qpos0 = np.empty((nworld, mjm.nq))
    qvel0 = np.empty((nworld, mjm.nv))
    for k, params in enumerate(dict.fromkeys(w.params for w in worlds)):
        ids = np.flatnonzero(index == k)
        data = mujoco.MjData(host[k])
        states = initial_states(host[k], [worlds[i].gait for i in ids], robot, params)
        for i, state in zip(ids, states, strict=True):
            mujoco.mj_setState(host[k], data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            qpos0[i], qvel0[i] = data.qpos, data.qvel
    tables, rows = [], np.zeros((nworld, int(total.max())), dtype=np.int32)
    targets = []
    for i, w in enumerate(worlds):
        steps = np.arange(total[i])
        t_gait = (steps - settle) * dt
        sent = GoalSchedule(w.gait, w.params, -settle * dt, gait_steps[i] * dt)
        first, row = _tick_rows(sent, t_gait)
        tables.append(sent.goals(t_gait[first]))
        rows[i, : total[i]] = row
        rec_steps = steps[settle::every]
        targets.append(w.gait.joint_targets(np.maximum((rec_steps - settle) * dt, 0.0)))
    table = np.zeros((nworld, max(len(t) for t in tables), robot.num_servos))
    for i, t in enumerate(tables):
        table[i, : len(t)] = t
    speed = np.array([w.params.servo.speed_limit_rad_s for w in worlds], dtype=float)
    return _HostInputs(
        gait_steps=gait_steps,
        total=total,
        qpos0=qpos0,
        qvel0=qvel0,
        qidx=pose.qpos_index(mjm, robot),
        table=table,
        rows=rows,
        vstep=np.where(np.isfinite(speed), speed * dt, np.inf),
        z_fall=np.array([pose.fall_limits(models[w.params], robot)[0] for w in worlds]),
        targets=targets,
    )


def _reset(a: dict, d: mjw.Data, qpos0: np.ndarray, qvel0: np.ndarray, qidx: np.ndarray) -> None:
    """The first state: before the run, and again after the warm-up step that compiled
    the kernels for the capture."""
    for name in ("step", "p_prev", "status", "fell", "done", "steps_run", "nrec"):
        a[name].zero_()
    a["cmd"].assign(qpos0[:, qidx])
    d.qpos.assign(qpos0.astype(np.float32))
    d.qvel.assign(qvel0.astype(np.float32))
    d.qacc_warmstart.zero_()
    d.time.zero_()
    d.overflow.zero_()


def _tick_rows(sent: GoalSchedule, t_gait: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first step of each controller tick, tick row of every step) for ``sent``'s grid;
    without a controller step (continuous control) every step is its own row."""
    if sent.step_s <= 0:
        n = len(t_gait)
        return np.arange(n), np.arange(n, dtype=np.int32)
    k = np.floor((t_gait - sent.latency_s) / sent.step_s + 1e-9).astype(np.int64)
    new = np.diff(k, prepend=k[0] - 1) != 0  # k never decreases along the steps
    return np.flatnonzero(new), (np.cumsum(new) - 1).astype(np.int32)


def _structure(model: mujoco.MjModel) -> tuple:
    """What worlds of one Warp model must share (backlash adds joints, for one)."""
    return (
        model.nq, model.nv, model.nu, model.nbody, model.ngeom, model.nsensordata,
        model.geom_type.tobytes(), model.geom_contype.tobytes(),
        model.geom_conaffinity.tobytes(), model.body_parentid.tobytes(),
    )  # fmt: skip
