"""The least-squares fits of every servo at once, and their uncertainty.

``lm_refine``: Levenberg-Marquardt of each servo's values on its own recording, all
servos in lockstep. ``joint_lm``: every servo's values and the shared ones as one
problem. ``band_restarts``: each servo's refinement restarted from a dead band half a
tick wider and narrower. ``servo_sds``: the Gauss-Newton standard deviations of the
joint fit. ``identify.per_servo`` runs them in turn (its docstring has the stages).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from evogait.identify.servo_replay import (
    COORDS,
    HI,
    LM_STEPS,
    LO,
    PER_SERVO,
    STEPS,
    Replays,
    rms,
    with_servo_values,
)
from evogait.identify.space import Space
from evogait.robot.params import RobotParams

SHARED_STEP = 0.01
"""Forward-difference step of a shared coordinate in the joint fit (unit cube of its box)."""
NOT_SHOWN = 1e-3
"""A coordinate whose residual sensitivity (ticks per box width, RMS over samples) is
below this is not shown by the recording."""


def _own_columns(
    replays: Replays,
    robot_of: Callable[[Mapping[int, Mapping[str, float]]], RobotParams],
    x: Mapping[int, Mapping[str, float]],
    res: Mapping[int, np.ndarray],
) -> dict[int, list[np.ndarray]]:
    """Per servo, the forward-difference Jacobian columns of its residuals ``res`` (at
    ``x``) in its own coordinates: one replay per coordinate, every servo moved at once
    (each servo's recording moves only it), a step of ``LM_STEPS`` (backwards at the top
    of the box)."""
    cols: dict[int, list[np.ndarray]] = {sid: [] for sid in replays.ids}
    for coord, (_, _lo, hi) in PER_SERVO.items():
        h = LM_STEPS[coord]
        moved = {}
        for sid in replays.ids:
            v = x[sid][coord]
            moved[sid] = {**x[sid], coord: v + h if v + h <= hi else v - h}
        rp = replays.residuals(robot_of(moved))
        for sid in replays.ids:
            cols[sid].append((rp[sid] - res[sid]) / (moved[sid][coord] - x[sid][coord]))
    return cols


def lm_refine(
    replays: Replays,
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
    err = {sid: rms(res[sid]) for sid in ids}
    lam = dict.fromkeys(ids, 1e-2)
    for it in range(iterations):
        cols = _own_columns(replays, lambda v: with_servo_values(shared, v), x, res)
        trial = {}
        for sid in ids:
            j = np.stack(cols[sid], axis=1)
            a = j.T @ j
            g = j.T @ res[sid]
            step = np.linalg.solve(a + lam[sid] * np.diag(np.diag(a) + 1e-9), -g)
            trial[sid] = {
                c: float(np.clip(x[sid][c] + d, PER_SERVO[c][1], PER_SERVO[c][2]))
                for c, d in zip(COORDS, step, strict=True)
            }
        rt = replays.residuals(with_servo_values(shared, trial))
        for sid in ids:
            e = rms(rt[sid])
            if e < err[sid]:
                x[sid], err[sid], lam[sid] = trial[sid], e, max(lam[sid] / 3, 1e-6)
            else:
                lam[sid] = min(lam[sid] * 4, 1e6)
        res = replays.residuals(with_servo_values(shared, x))
        worst = max(err.values())
        progress(f"refine: iteration {it + 1}/{iterations}, worst servo {worst:.2f} ticks RMS")
    return x, err


BAND_RESTARTS_TICKS = (0.5, -0.5)
"""Dead-band shifts of the restarts after the joint fit (``band_restarts``)."""


def band_restarts(
    replays: Replays,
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
    err = {sid: rms(res[sid]) for sid in replays.ids}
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
        refined, errors = lm_refine(replays, shared, alt, iterations, progress)
        for sid in replays.ids:
            if errors[sid] < err[sid]:
                x[sid], err[sid] = refined[sid], errors[sid]
    return x


def joint_lm(
    replays: Replays,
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
    ``lm_refine``) and one per shared coordinate (unit cube of ``space``) give the
    Jacobian; its normal equations are solved whole (per servo an own block, all
    coupled through the shared columns). A step is taken only if it lowers the total
    squared error; otherwise the damping grows and it is tried again (up to 4 times);
    an iteration with no step ends the fit."""
    ids = replays.ids
    n_own, m = len(COORDS), space.dim

    def robot(x: Mapping[int, Mapping[str, float]], u: np.ndarray) -> RobotParams:
        return with_servo_values(space.apply(space.from_unit(u)), x)

    def total(res: Mapping[int, np.ndarray]) -> float:
        return rms(np.concatenate([res[sid] for sid in ids]))

    x = {sid: dict(values[sid]) for sid in ids}
    u = np.asarray(shared_u, dtype=float).copy()
    res = replays.residuals(robot(x, u))
    err, lam = total(res), 1e-2
    for it in range(iterations):
        own = _own_columns(replays, lambda v, u=u: robot(v, u), x, res)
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
                    for b, c in enumerate(COORDS)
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


def servo_sds(
    replays: Replays,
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
    n_own, m = len(COORDS), space.dim
    size = n_own * len(ids) + m
    info = np.zeros((size, size))
    shown_all = np.zeros(size, dtype=bool)
    box = HI - LO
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
        hidden[sid] = tuple(co for co, ok in zip(COORDS, shown, strict=True) if not ok)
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
        out = dict(zip(COORDS, (float(v) for v in sd), strict=True))
        out["latency_s"] = max(out["latency_s"], dt / math.sqrt(12.0))
        sds[sid] = out
    return sds, hidden


__all__ = [
    "BAND_RESTARTS_TICKS",
    "NOT_SHOWN",
    "SHARED_STEP",
    "band_restarts",
    "joint_lm",
    "lm_refine",
    "servo_sds",
]
