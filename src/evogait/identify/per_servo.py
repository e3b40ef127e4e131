"""Identify each servo on its own: dead time, stiffness, dead band, punch and zero.

Input: one calibration recording per servo (``evogait calibrate``: the robot on the
stand, the servo stepped and chirped while the others hold, only it read). Each servo's
five values are fitted to its own recording, the rest (the strength, the back-EMF
damping, the gear friction, the rotor inertia) are shared by all servos and fitted to
all recordings:

    grid      every servo's dead time over LATENCY_GRID_S, the rest nominal
    global    per servo, CMA-ES (pycma) over its five coordinates in the unit cube
              of their boxes (``PER_SERVO``), from the grid's dead time
    refine    per servo, Levenberg-Marquardt from the global stage's best
    grid      every servo's dead band over MARGIN_GRID_TICKS (kept only where it
              lowers the servo's error), then refine again
    joint     Levenberg-Marquardt of every servo's values and the shared ones as one
              problem (``_joint_lm``)
    restarts  per servo, refinements from its dead band shifted by +-0.5 tick with the
              nominal punch, kept where better (``_band_restarts``); the joint fit again

The global stage finds the basin (a dead time, a slow response and a wide dead band
look alike to a local search); the refinement finds the bottom, which CMA-ES reaches
only after many more evaluations (on a synthetic robot: 0.65 ticks RMS, the noise
floor, after 12 iterations where 160 CMA-ES evaluations stayed at 1.1). The shared
values must move together with the servos' (a common inertia trades against every
servo's stiffness and dead time): a search of the shared values alone, the servos held,
stayed at the nominal values, and every servo's dead time then came out 9 ms early on a
synthetic robot at slope 64; the joint fit found them within 2 ms.

The servos' searches run in lockstep: candidate k of every servo goes into one robot
(each servo's own table entries), and one simulation of all the recordings (each
recording moves only its own servo) scores every servo's candidate k on its own
recording. A servo's candidate does move the others' holding pose a little; their
errors are measured only on their own, moving, recording.

Uncertainty. At the fitted values, the replay's residuals (ticks, every sample of each
servo's recording) are differentiated by central differences (``STEPS``; the shared
values too), and the covariance is the Gauss-Newton one of the joint fit, the inverse of
sum_i w_i J_i^T J_i over the servos, each servo's weight w_i = 1 / s_i^2 deflated by
(1 - rho) / (1 + rho) for the lag-1 autocorrelation rho of its residuals (correlated
residuals carry less information than their count); a servo's sd thus includes what the
shared values' own spread does to it. A coordinate the
recording does not move (a column of J near zero) is reported as not shown, with the
standard deviation of a uniform over its box. The physics step (2.5 ms) also limits a
dead time's resolution: its sd is at least dt / sqrt(12).

Seeds: servo i's CMA-ES of round r uses pycma seed ``fit.pycma_seed(seed, 100 * r + i)``
(servo index i in the robot's order).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from evogait import units
from evogait.errors import InputError
from evogait.identify.fit import nominal_robot, pycma_seed
from evogait.identify.replay import (
    SETTLE_S,
    UNSTABLE_PENALTY_TICKS,
    Segment,
    segment_params,
    segments,
)
from evogait.identify.space import Space
from evogait.recording import Recording, RecordingError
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
SHARED = ("strength", "damping", "friction", "armature")
"""Shared parameters (``space.PARAMETERS`` names), fitted together with every servo's
values (``_joint_lm``). On the stand a servo's load is mostly its own rotor, so scaling
every torque and the rotor inertia together replays almost the same: almost, because
the links' own inertias (known from the model) and the torque limit do not scale, and
over every sample of 18 recordings that is enough (a common factor of 1.2 on the torques
and the inertia raises a synthetic robot's error from 0.650 to 0.674 ticks RMS)."""
STEPS = {
    "latency_s": 0.005,
    "stiffness_scale": 0.05,
    "margin_ticks": 0.5,
    "punch_scale": 0.2,
    "zero_offset_ticks": 0.5,
}
"""Central-difference half steps of the uncertainty, physical units (a latency step of
two physics steps: a dead time moves the replay only in whole steps)."""
SHARED_STEP = 0.01
"""Forward-difference step of a shared coordinate in the joint fit (unit cube of its box)."""
JOINT_ITERATIONS = 8
"""Iterations of the joint fit, by default (it stops sooner once no step lowers the error)."""
POPSIZE = 8
SIGMA0 = 0.2
MIN_MOTION_TICKS = 4
"""A recording whose servo moves less than this shows nothing (not powered, blocked)."""
NOT_SHOWN = 1e-3
"""A coordinate whose residual sensitivity (ticks per box width, RMS over samples) is
below this is not shown by the recording."""


@dataclass(frozen=True)
class ServoFit:
    """One servo's identified values."""

    servo_id: int
    values: dict[str, float]
    """Per ``PER_SERVO`` coordinate, the fitted value."""
    sd: dict[str, float]
    """One standard deviation of each (module docstring)."""
    not_shown: tuple[str, ...]
    """Coordinates the recording could not show."""
    error_before: float
    """RMS error in ticks with the nominal servo (and nominal shared values)."""
    error_after: float
    samples: int


@dataclass(frozen=True)
class PerServoFit:
    """What ``identify_per_servo`` found."""

    servos: dict[int, ServoFit]
    shared_labels: tuple[str, ...]
    shared_nominal: np.ndarray
    shared_fitted: np.ndarray
    params: RobotParams
    """The nominal robot with every fitted value (its per-servo tables filled), at the
    recordings' compliance slope when they share one (the stiffness measured is the
    stiffness at that slope)."""
    error_before: float
    error_after: float
    evaluations: int
    """Simulations of every recording."""


def _moving_speed(rec: Recording) -> int:
    speed = rec.settings.get("moving_speed", 0) if isinstance(rec.settings, Mapping) else 0
    ok = isinstance(speed, int) and not isinstance(speed, bool) and 0 <= speed <= 1023
    return int(speed) if ok else 0


def check_servo_recordings(recordings: Sequence[Recording]) -> dict[int, Recording]:
    """{servo ID: its recording}; InputError (one line naming the servo) for a recording
    that reads another number of servos than one, a servo recorded twice, no motion or
    a saturated reading."""
    out: dict[int, Recording] = {}
    for rec in recordings:
        if rec.kind != "step" or len(rec.sampled_ids) != 1:
            raise InputError(
                "identify --per-servo: each recording must be one servo's calibration test "
                f"(kind step, one servo read); got kind {rec.kind} reading {len(rec.sampled_ids)}"
            )
        (sid,) = rec.sampled_ids
        if sid in out:
            raise InputError(f"identify --per-servo: servo {sid} is recorded twice")
        pos = np.asarray(rec.position_ticks, dtype=float)[:, 0]
        if np.ptp(pos) < MIN_MOTION_TICKS:
            raise InputError(
                f"servo {sid}: its recording shows no motion (moved {np.ptp(pos):.0f} ticks): "
                "is it powered, free to move and on the bus?"
            )
        if pos.min() <= 0 or pos.max() >= units.TICKS_MAX:
            raise InputError(
                f"servo {sid}: its recording is saturated (reads {pos.min():.0f}..{pos.max():.0f}"
                " ticks, the end of the range): recalibrate its zero"
            )
        out[int(sid)] = rec
    if not out:
        raise InputError("identify --per-servo needs at least one servo's recording")
    return out


class _Replays:
    """Every servo's segments, simulated together: per servo, its residuals in ticks."""

    def __init__(self, sim: Simulator, recs: Mapping[int, Recording]):
        self.sim = sim
        self.ids = sorted(recs)
        self.speed = {sid: _moving_speed(rec) for sid, rec in recs.items()}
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


def _rms(r: np.ndarray) -> float:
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


_LO = np.array([lo for _, lo, _ in PER_SERVO.values()])
_HI = np.array([hi for _, _, hi in PER_SERVO.values()])
_COORDS = tuple(PER_SERVO)


def _to_values(x: np.ndarray) -> dict[str, float]:
    v = _LO + np.clip(x, 0.0, 1.0) * (_HI - _LO)
    return dict(zip(_COORDS, (float(a) for a in v), strict=True))


def _to_unit(values: Mapping[str, float]) -> np.ndarray:
    v = np.array([values[c] for c in _COORDS])
    return np.clip((v - _LO) / (_HI - _LO), 0.0, 1.0)


LATENCY_GRID_S = tuple(np.round(np.arange(0.0, 0.1001, 0.005), 4))
"""Dead times tried for every servo at once before its first search (s)."""


MARGIN_GRID_TICKS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)
"""Dead bands tried for every servo at once after the first refinement (ticks)."""


def _grid(
    replays: _Replays,
    shared: RobotParams,
    start: Mapping[int, Mapping[str, float]],
    coord: str,
    grid: Sequence[float],
) -> dict[int, dict[str, float]]:
    """``start`` with each servo's ``coord`` set to the best of ``grid`` and of its own
    value, every servo at once (one replay per grid value)."""
    res = replays.residuals(with_servo_values(shared, start))
    best = {sid: (_rms(res[sid]), start[sid][coord]) for sid in replays.ids}
    for value in grid:
        cand = {sid: {**start[sid], coord: float(value)} for sid in replays.ids}
        res = replays.residuals(with_servo_values(shared, cand))
        for sid in replays.ids:
            e = _rms(res[sid])
            if e < best[sid][0]:
                best[sid] = (e, float(value))
    return {sid: {**start[sid], coord: best[sid][1]} for sid in replays.ids}


def _per_servo_round(
    replays: _Replays,
    shared: RobotParams,
    start: Mapping[int, Mapping[str, float]],
    seed: int,
    rnd: int,
    max_evals: int,
    progress: Callable[[str], None],
) -> tuple[dict[int, dict[str, float]], dict[int, float]]:
    """Lockstep CMA-ES of every servo from ``start`` (module docstring)."""
    import cma

    ids = replays.ids
    best = {sid: (math.inf, _to_unit(start[sid])) for sid in ids}
    es = {}
    for i, sid in enumerate(ids):
        opts = {
            "seed": pycma_seed(seed, 100 * rnd + i),
            "bounds": [0.0, 1.0],
            "popsize": POPSIZE,
            "maxfevals": max_evals,
            "verbose": -9,
            "tolfun": 1e-3,
        }
        es[sid] = cma.CMAEvolutionStrategy(list(best[sid][1]), SIGMA0, opts)
    generation = 0
    while any(not e.stop() for e in es.values()):
        generation += 1
        active = [sid for sid in ids if not es[sid].stop()]
        asked = {sid: es[sid].ask() for sid in active}
        errors: dict[int, list[float]] = {sid: [] for sid in active}
        for k in range(POPSIZE):
            cand = {sid: _to_values(best[sid][1]) for sid in ids}
            for sid in active:
                cand[sid] = _to_values(np.asarray(asked[sid][k]))
            res = replays.residuals(with_servo_values(shared, cand))
            for sid in active:
                e = _rms(res[sid])
                errors[sid].append(e)
                if e < best[sid][0]:
                    best[sid] = (e, np.clip(np.asarray(asked[sid][k]), 0.0, 1.0))
        for sid in active:
            es[sid].tell(asked[sid], errors[sid])
        worst = max(best[s][0] for s in ids)
        progress(
            f"round {rnd}: generation {generation}, {len(active)} servos searching, "
            f"worst servo {worst:.2f} ticks RMS"
        )
    return {sid: _to_values(best[sid][1]) for sid in ids}, {sid: best[sid][0] for sid in ids}


LM_STEPS = {**{c: STEPS[c] for c in STEPS}, "latency_s": 0.0025}
"""Forward-difference steps of the Levenberg-Marquardt refinement (a dead time: one
physics step)."""


def _lm_refine(
    replays: _Replays,
    shared: RobotParams,
    values: Mapping[int, Mapping[str, float]],
    iterations: int,
    progress: Callable[[str], None],
) -> tuple[dict[int, dict[str, float]], dict[int, float]]:
    """Levenberg-Marquardt of every servo at once: one replay of all recordings per
    coordinate gives every servo's Jacobian column (each servo's recording moves only
    it), so an iteration costs len(PER_SERVO) + 2 replays for all the servos. Within
    the boxes (a step is clipped to them); a step that does not lower a servo's error is
    not taken and that servo's damping grows."""
    ids = replays.ids
    x = {sid: dict(values[sid]) for sid in ids}
    res = replays.residuals(with_servo_values(shared, x))
    err = {sid: _rms(res[sid]) for sid in ids}
    lam = dict.fromkeys(ids, 1e-2)
    for it in range(iterations):
        cols: dict[int, list[np.ndarray]] = {sid: [] for sid in ids}
        for coord, (_, _lo, hi) in PER_SERVO.items():
            h = LM_STEPS[coord]
            moved = {}
            for sid in ids:
                v = x[sid][coord]
                moved[sid] = {**x[sid], coord: v + h if v + h <= hi else v - h}
            rp = replays.residuals(with_servo_values(shared, moved))
            for sid in ids:
                dv = moved[sid][coord] - x[sid][coord]
                cols[sid].append((rp[sid] - res[sid]) / dv)
        trial = {}
        for sid in ids:
            j = np.stack(cols[sid], axis=1)
            a = j.T @ j
            g = j.T @ res[sid]
            step = np.linalg.solve(a + lam[sid] * np.diag(np.diag(a) + 1e-9), -g)
            trial[sid] = {
                c: float(np.clip(x[sid][c] + d, PER_SERVO[c][1], PER_SERVO[c][2]))
                for c, d in zip(_COORDS, step, strict=True)
            }
        rt = replays.residuals(with_servo_values(shared, trial))
        for sid in ids:
            e = _rms(rt[sid])
            if e < err[sid]:
                x[sid], err[sid], lam[sid] = trial[sid], e, max(lam[sid] / 3, 1e-6)
            else:
                lam[sid] = min(lam[sid] * 4, 1e6)
        res = replays.residuals(with_servo_values(shared, x))
        worst = max(err.values())
        progress(f"refine: iteration {it + 1}/{iterations}, worst servo {worst:.2f} ticks RMS")
    return x, err


BAND_RESTARTS_TICKS = (0.5, -0.5)
"""Dead-band shifts of the restarts after the joint fit (``_band_restarts``)."""


def _band_restarts(
    replays: _Replays,
    shared: RobotParams,
    values: Mapping[int, Mapping[str, float]],
    iterations: int,
    progress: Callable[[str], None],
) -> dict[int, dict[str, float]]:
    """Per servo, the better of its values and of a refinement restarted from its dead
    band shifted by each of BAND_RESTARTS_TICKS with the nominal punch. A wider dead band
    with punch and a narrower one without it answer the small steps alike, and a local
    search that reached a punch of 0 stays there (on a synthetic robot at slope 16, 7 of
    18 servos' dead bands came out 0.5-0.7 ticks narrow; after the restarts none)."""
    x = {sid: dict(values[sid]) for sid in replays.ids}
    res = replays.residuals(with_servo_values(shared, x))
    err = {sid: _rms(res[sid]) for sid in replays.ids}
    hi = PER_SERVO["margin_ticks"][2]
    for shift in BAND_RESTARTS_TICKS:
        alt = {
            sid: {
                **v,
                "margin_ticks": min(max(v["margin_ticks"] + shift, 0.0), hi),
                "punch_scale": 1.0,
            }
            for sid, v in x.items()
        }
        progress(f"restart: dead band {shift:+.1f} tick, nominal punch")
        refined, errors = _lm_refine(replays, shared, alt, iterations, progress)
        for sid in replays.ids:
            if errors[sid] < err[sid]:
                x[sid], err[sid] = refined[sid], errors[sid]
    return x


def _joint_lm(
    replays: _Replays,
    space: Space,
    values: Mapping[int, Mapping[str, float]],
    shared_u: np.ndarray,
    iterations: int,
    progress: Callable[[str], None],
) -> tuple[dict[int, dict[str, float]], np.ndarray]:
    """Levenberg-Marquardt of every servo's values and the shared ones together.

    The shared values move every servo's replay, and the servos' values trade against
    them (a servo that is slower to respond looks like one that starts later, a common
    inertia like common torques), so they are fitted as one least-squares problem: per
    iteration one replay per per-servo coordinate (all servos at once, as
    ``_lm_refine``) and one per shared coordinate (unit cube of ``space``) give the
    Jacobian; its normal equations are solved whole (per servo an own block, all
    coupled through the shared columns). A step is taken only if it lowers the total
    squared error; otherwise the damping grows and it is tried again (up to 4 times);
    an iteration with no step ends the fit."""
    ids = replays.ids
    n_own, m = len(_COORDS), space.dim

    def robot(x: Mapping[int, Mapping[str, float]], u: np.ndarray) -> RobotParams:
        return with_servo_values(space.apply(space.from_unit(u)), x)

    def total(res: Mapping[int, np.ndarray]) -> float:
        return _rms(np.concatenate([res[sid] for sid in ids]))

    x = {sid: dict(values[sid]) for sid in ids}
    u = np.asarray(shared_u, dtype=float).copy()
    res = replays.residuals(robot(x, u))
    err, lam = total(res), 1e-2
    for it in range(iterations):
        own: dict[int, list[np.ndarray]] = {sid: [] for sid in ids}
        for coord, (_, _lo, hi) in PER_SERVO.items():
            h = LM_STEPS[coord]
            moved = {}
            for sid in ids:
                v = x[sid][coord]
                moved[sid] = {**x[sid], coord: v + h if v + h <= hi else v - h}
            rp = replays.residuals(robot(moved, u))
            for sid in ids:
                own[sid].append((rp[sid] - res[sid]) / (moved[sid][coord] - x[sid][coord]))
        cross: dict[int, list[np.ndarray]] = {sid: [] for sid in ids}
        for k in range(m):
            du = SHARED_STEP if u[k] + SHARED_STEP <= 1.0 else -SHARED_STEP
            uk = u.copy()
            uk[k] += du
            rp = replays.residuals(robot(x, uk))
            for sid in ids:
                cross[sid].append((rp[sid] - res[sid]) / du)
        size = n_own * len(ids) + m
        a, g = np.zeros((size, size)), np.zeros(size)
        for i, sid in enumerate(ids):
            j, s = np.stack(own[sid], axis=1), np.stack(cross[sid], axis=1)
            blk = slice(n_own * i, n_own * (i + 1))
            a[blk, blk] = j.T @ j
            a[blk, size - m :] = j.T @ s
            a[size - m :, blk] = s.T @ j
            a[size - m :, size - m :] += s.T @ s
            g[blk] = j.T @ res[sid]
            g[size - m :] += s.T @ res[sid]
        taken = False
        for _ in range(4):
            step = np.linalg.solve(a + lam * np.diag(np.diag(a) + 1e-9), -g)
            xt = {
                sid: {
                    c: float(
                        np.clip(x[sid][c] + step[n_own * i + b], PER_SERVO[c][1], PER_SERVO[c][2])
                    )
                    for b, c in enumerate(_COORDS)
                }
                for i, sid in enumerate(ids)
            }
            ut = np.clip(u + step[size - m :], 0.0, 1.0)
            rt = replays.residuals(robot(xt, ut))
            et = total(rt)
            if et < err:
                x, u, res, err, lam = xt, ut, rt, et, max(lam / 3, 1e-6)
                taken = True
                break
            lam = min(lam * 4, 1e6)
        progress(f"joint: iteration {it + 1}/{iterations}, {err:.3f} ticks RMS")
        if not taken:
            break
    return x, u


def _uncertainty(
    replays: _Replays,
    space: Space,
    shared_u: np.ndarray,
    values: Mapping[int, Mapping[str, float]],
    residual: Mapping[int, np.ndarray],
) -> tuple[dict[int, dict[str, float]], dict[int, tuple[str, ...]]]:
    """Per servo, the sd of each coordinate and the coordinates not shown (module
    docstring): the covariance of the joint fit, every servo's values and the shared ones
    together, so a servo's sd includes what the shared values' own spread does to it."""

    def robot(x: Mapping[int, Mapping[str, float]], u: np.ndarray) -> RobotParams:
        return with_servo_values(space.apply(space.from_unit(u)), x)

    ids = replays.ids
    jac: dict[int, list[np.ndarray]] = {sid: [] for sid in ids}
    for coord, (_, lo, hi) in PER_SERVO.items():
        h = STEPS[coord]
        plus, minus = {}, {}
        for sid in ids:
            v = values[sid][coord]
            plus[sid] = {**values[sid], coord: min(hi, v + h)}
            minus[sid] = {**values[sid], coord: max(lo, v - h)}
        rp = replays.residuals(robot(plus, shared_u))
        rm = replays.residuals(robot(minus, shared_u))
        for sid in ids:
            width = plus[sid][coord] - minus[sid][coord]
            jac[sid].append((rp[sid] - rm[sid]) / width if width > 0 else np.zeros_like(rp[sid]))
    cross: dict[int, list[np.ndarray]] = {sid: [] for sid in ids}
    for k in range(space.dim):
        up, down = shared_u.copy(), shared_u.copy()
        up[k], down[k] = min(1.0, up[k] + 2 * SHARED_STEP), max(0.0, down[k] - 2 * SHARED_STEP)
        rp = replays.residuals(robot(values, up))
        rm = replays.residuals(robot(values, down))
        for sid in ids:
            cross[sid].append((rp[sid] - rm[sid]) / (up[k] - down[k]))
    n_own, m = len(_COORDS), space.dim
    size = n_own * len(ids) + m
    info = np.zeros((size, size))
    shown_all = np.zeros(size, dtype=bool)
    box = _HI - _LO
    hidden = {}
    for i, sid in enumerate(ids):
        r = residual[sid]
        j, c = np.stack(jac[sid], axis=1), np.stack(cross[sid], axis=1)
        n = r.size
        s2 = float(np.sum(r**2)) / max(n - n_own, 1)
        rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if n > 2 and np.std(r) > 0 else 0.0
        rho = min(max(rho, 0.0), 0.99)
        weight = (1 - rho) / (1 + rho) / max(s2, 1e-12)  # correlated residuals tell less
        blk = slice(n_own * i, n_own * (i + 1))
        full = np.concatenate([j, c], axis=1)
        idx = np.r_[np.arange(n_own * i, n_own * (i + 1)), np.arange(size - m, size)]
        info[np.ix_(idx, idx)] += weight * (full.T @ full)
        shown = np.sqrt(np.mean(j**2, axis=0)) * box > NOT_SHOWN
        shown_all[blk] = shown
        hidden[sid] = tuple(co for co, ok in zip(_COORDS, shown, strict=True) if not ok)
    shown_all[size - m :] = np.diag(info)[size - m :] > 0
    var = np.zeros(size)
    if shown_all.any():
        keep = np.flatnonzero(shown_all)
        var[keep] = np.clip(np.diag(np.linalg.pinv(info[np.ix_(keep, keep)])), 0.0, None)
    dt = space.apply(space.from_unit(shared_u)).sim_dt
    sds = {}
    for i, sid in enumerate(ids):
        blk = slice(n_own * i, n_own * (i + 1))
        sd = np.where(shown_all[blk], np.sqrt(var[blk]), box / math.sqrt(12.0))  # uniform
        out = dict(zip(_COORDS, (float(v) for v in sd), strict=True))
        out["latency_s"] = max(out["latency_s"], dt / math.sqrt(12.0))
        sds[sid] = out
    return sds, hidden


def identify_per_servo(
    recordings: Sequence[Recording],
    *,
    seed: int = 0,
    max_evals: int = 64,
    lm_iterations: int = 12,
    joint_iterations: int = JOINT_ITERATIONS,
    nominal: RobotParams | None = None,
    num_threads: int | None = None,
    progress_fn: Callable[[str], None] | None = None,
) -> PerServoFit:
    """Fit every servo's ``PER_SERVO`` values and the ``SHARED`` ones (module docstring).

    Args:
      recordings: one calibration recording per servo (``check_servo_recordings``).
      seed: root of the searches' seeds.
      max_evals: CMA-ES evaluations per servo (the global stage).
      lm_iterations: Levenberg-Marquardt iterations of each per-servo refinement.
      joint_iterations: iterations of the joint fit of the servos and the shared values
        (0: the shared values stay nominal).
      nominal: the robot to start from (None: the recordings' robot at their mass).
      num_threads: simulator threads (None: one per core); never changes a result.
      progress_fn: told one line per generation.
    """
    if max_evals < 1 or joint_iterations < 0 or lm_iterations < 0:
        raise InputError("`max_evals` must be >= 1, `joint_iterations` and `lm_iterations` >= 0")
    recs = check_servo_recordings(recordings)
    base = nominal or nominal_robot(list(recs.values()))
    slopes = {int(x) for rec in recs.values() for x in np.unique(rec.goal_slope)}
    if len(slopes) == 1:  # the robot is identified at the slope its gaits play at
        base = replace(base, servo=replace(base.servo, compliance_slope=slopes.pop()))
    progress = progress_fn or (lambda _line: None)
    with Simulator(num_threads=num_threads) as sim:
        replays = _Replays(sim, recs)
        start = {sid: nominal_values(base, sid) for sid in replays.ids}
        before = replays.residuals(with_servo_values(base, start))
        start = _grid(replays, base, start, "latency_s", LATENCY_GRID_S)
        values, _ = _per_servo_round(replays, base, start, seed, 1, max_evals, progress)
        values, _ = _lm_refine(replays, base, values, lm_iterations, progress)
        values = _grid(replays, base, values, "margin_ticks", MARGIN_GRID_TICKS)
        values, _ = _lm_refine(replays, base, values, lm_iterations, progress)
        space = Space(SHARED, base)
        shared_u = space.to_unit(space.values(base))
        if joint_iterations > 0:
            values, shared_u = _joint_lm(
                replays, space, values, shared_u, joint_iterations, progress
            )
            shared = space.apply(space.from_unit(shared_u))
            values = _band_restarts(replays, shared, values, max(lm_iterations // 2, 1), progress)
            values, shared_u = _joint_lm(
                replays, space, values, shared_u, max(joint_iterations // 2, 1), progress
            )
        shared_x = space.from_unit(shared_u)
        shared = space.apply(shared_x)
        params = with_servo_values(shared, values)
        after = replays.residuals(params)
        progress(f"uncertainty: {2 * (len(PER_SERVO) + space.dim)} replays of every recording")
        sds, hidden = _uncertainty(replays, space, shared_u, values, after)
        calls = replays.calls
    servos = {
        sid: ServoFit(
            servo_id=sid,
            values=values[sid],
            sd=sds[sid],
            not_shown=hidden[sid],
            error_before=_rms(before[sid]),
            error_after=_rms(after[sid]),
            samples=int(after[sid].size),
        )
        for sid in sorted(recs)
    }
    return PerServoFit(
        servos=servos,
        shared_labels=tuple(space.labels),
        shared_nominal=space.values(base),
        shared_fitted=np.asarray(shared_x, dtype=float),
        params=params,
        error_before=_rms(np.concatenate(list(before.values()))),
        error_after=_rms(np.concatenate(list(after.values()))),
        evaluations=calls,
    )


__all__ = [
    "PER_SERVO",
    "SHARED",
    "PerServoFit",
    "RecordingError",
    "ServoFit",
    "check_servo_recordings",
    "identify_per_servo",
    "nominal_values",
    "with_servo_values",
]
