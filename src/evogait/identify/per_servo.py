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
              problem (``servo_lsq.joint_lm``)
    restarts  per servo, refinements from its dead band shifted by +-0.5 tick with the
              nominal punch, kept where better (``servo_lsq.band_restarts``); the joint fit again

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
servo's recording) are differentiated by central differences (``servo_replay.STEPS``; the shared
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
from evogait.identify.servo_lsq import band_restarts, joint_lm, lm_refine, servo_sds
from evogait.identify.servo_replay import (
    PER_SERVO,
    Replays,
    nominal_values,
    rms,
    to_unit,
    to_values,
    with_servo_values,
)
from evogait.identify.space import Space
from evogait.recording import Recording, RecordingError
from evogait.robot.params import RobotParams
from evogait.sim.rollout import Simulator

SHARED = ("strength", "damping", "friction", "armature")
"""Shared parameters (``space.PARAMETERS`` names), fitted together with every servo's
values (``servo_lsq.joint_lm``). On the stand a servo's load is mostly its own rotor, so scaling
every torque and the rotor inertia together replays almost the same: almost, because
the links' own inertias (known from the model) and the torque limit do not scale, and
over every sample of 18 recordings that is enough (a common factor of 1.2 on the torques
and the inertia raises a synthetic robot's error from 0.650 to 0.674 ticks RMS)."""
JOINT_ITERATIONS = 8
"""Iterations of the joint fit, by default (it stops sooner once no step lowers the error)."""
POPSIZE = 8
SIGMA0 = 0.2
MIN_MOTION_TICKS = 4
"""A recording whose servo moves less than this shows nothing (not powered, blocked)."""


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


LATENCY_GRID_S = tuple(np.round(np.arange(0.0, 0.1001, 0.005), 4))
"""Dead times tried for every servo at once before its first search (s)."""


MARGIN_GRID_TICKS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)
"""Dead bands tried for every servo at once after the first refinement (ticks)."""


def _grid(
    replays: Replays,
    shared: RobotParams,
    start: Mapping[int, Mapping[str, float]],
    coord: str,
    grid: Sequence[float],
) -> dict[int, dict[str, float]]:
    """``start`` with each servo's ``coord`` set to the best of ``grid`` and of its own
    value, every servo at once (one replay per grid value)."""
    res = replays.residuals(with_servo_values(shared, start))
    best = {sid: (rms(res[sid]), start[sid][coord]) for sid in replays.ids}
    for value in grid:
        cand = {sid: {**start[sid], coord: float(value)} for sid in replays.ids}
        res = replays.residuals(with_servo_values(shared, cand))
        for sid in replays.ids:
            e = rms(res[sid])
            if e < best[sid][0]:
                best[sid] = (e, float(value))
    return {sid: {**start[sid], coord: best[sid][1]} for sid in replays.ids}


def _per_servo_round(
    replays: Replays,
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
    best = {sid: (math.inf, to_unit(start[sid])) for sid in ids}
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
            cand = {sid: to_values(best[sid][1]) for sid in ids}
            for sid in active:
                cand[sid] = to_values(np.asarray(asked[sid][k]))
            res = replays.residuals(with_servo_values(shared, cand))
            for sid in active:
                e = rms(res[sid])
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
    return {sid: to_values(best[sid][1]) for sid in ids}, {sid: best[sid][0] for sid in ids}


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
        replays = Replays(sim, recs)
        start = {sid: nominal_values(base, sid) for sid in replays.ids}
        before = replays.residuals(with_servo_values(base, start))
        start = _grid(replays, base, start, "latency_s", LATENCY_GRID_S)
        values, _ = _per_servo_round(replays, base, start, seed, 1, max_evals, progress)
        values, _ = lm_refine(replays, base, values, lm_iterations, progress)
        values = _grid(replays, base, values, "margin_ticks", MARGIN_GRID_TICKS)
        values, _ = lm_refine(replays, base, values, lm_iterations, progress)
        space = Space(SHARED, base)
        shared_u = space.to_unit(space.values(base))
        if joint_iterations > 0:
            values, shared_u = joint_lm(
                replays, space, values, shared_u, joint_iterations, progress
            )
            shared = space.apply(space.from_unit(shared_u))
            values = band_restarts(replays, shared, values, max(lm_iterations // 2, 1), progress)
            values, shared_u = joint_lm(
                replays, space, values, shared_u, max(joint_iterations // 2, 1), progress
            )
        shared_x = space.from_unit(shared_u)
        shared = space.apply(shared_x)
        params = with_servo_values(shared, values)
        after = replays.residuals(params)
        progress(f"uncertainty: {2 * (len(PER_SERVO) + space.dim)} replays of every recording")
        sds, hidden = servo_sds(replays, space, shared_u, values, after)
        calls = replays.calls
    servos = {
        sid: ServoFit(
            servo_id=sid,
            values=values[sid],
            sd=sds[sid],
            not_shown=hidden[sid],
            error_before=rms(before[sid]),
            error_after=rms(after[sid]),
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
        error_before=rms(np.concatenate(list(before.values()))),
        error_after=rms(np.concatenate(list(after.values()))),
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
