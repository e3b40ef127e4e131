"""Gait metrics: pure functions of a simulated ``Trajectory``.

Each metric takes a trajectory (plus explicit parameters) and returns a number; none
of them simulates, prints or raises on an unstable rollout.

Fall convention: a trajectory falls at the first sample k where the height of the
tracked torso point P, ``p_pos[k, 2]``, is below ``z_fall_m``. Every trajectory metric
is evaluated over the samples up to and including that fall sample (the valid part,
``valid_slice``), so a rollout stopped at the fall and one simulated to the end give
the same metrics. Without a fall, the whole trajectory is valid.

References:
  Thesis sections 2.3.3 (eq. 2.4 distance, eq. 2.5 ZMP fitness, smooth cycles, energy)
  and 4.2 (eq. 4.1 straightness, eq. 4.2 fall penalty, eq. 4.3 backwards sway).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from evogait.sim.trajectory import Trajectory

GRAVITY_M_S2 = 9.81
# A foot is in contact when its vertical ground force exceeds this fraction of the
# robot's weight (filters grazing contacts that carry no load).
CONTACT_WEIGHT_FRACTION = 0.02

DESCRIPTOR_KEYS = ("forward_speed_m_s", "turn_rate_deg_s", "lateral_speed_m_s")
"""``compute_metrics`` keys a behaviour repertoire can use as descriptors, in this order:
forward speed (m/s, negative = backward), turn rate (deg/s, positive = left) and lateral
speed (m/s, positive = left), all in the torso's own frame over the valid samples."""


def fall_index(traj: Trajectory, z_fall_m: float) -> int | None:
    """Index of the first sample where P is below the fall height.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m; falling means ``p_pos[k, 2] < z_fall_m``.

    Returns:
      The sample index k of the fall, or None if P never went below ``z_fall_m``.
    """
    below = np.flatnonzero(np.asarray(traj.p_pos)[:, 2] < z_fall_m)
    return int(below[0]) if below.size else None


def valid_slice(traj: Trajectory, z_fall_m: float) -> slice:
    """Sample range the metrics are evaluated on.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      ``slice(0, k + 1)`` when the trajectory falls at sample k, else
      ``slice(0, N)`` for N samples.
    """
    k = fall_index(traj, z_fall_m)
    return slice(0, traj.num_samples if k is None else k + 1)


def time_to_fall(traj: Trajectory, z_fall_m: float) -> float | None:
    """Time of the fall sample.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      ``time_s`` at the fall sample in s, or None if the trajectory did not fall.
    """
    k = fall_index(traj, z_fall_m)
    return None if k is None else float(traj.time_s[k])


def fell(traj: Trajectory, z_fall_m: float) -> bool:
    """Whether P went below the fall height at any sample.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      True if the trajectory fell.
    """
    return fall_index(traj, z_fall_m) is not None


def displacement(traj: Trajectory, z_fall_m: float) -> tuple[float, float]:
    """Horizontal displacement of P from sample 0 to the last valid sample.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      (dx, dy) in m; (0.0, 0.0) for an empty trajectory.
    """
    p = np.asarray(traj.p_pos)[valid_slice(traj, z_fall_m)]
    if p.shape[0] == 0:
        return 0.0, 0.0
    dx, dy = p[-1, :2] - p[0, :2]
    return float(dx), float(dy)


def euclidean_distance(traj: Trajectory, z_fall_m: float) -> float:
    """Straight-line distance P travelled, thesis eq. 2.4.

    F = sqrt((x_t - x_0)^2 + (y_t - y_0)^2), with t the last valid sample.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      Distance in m (>= 0).
    """
    dx, dy = displacement(traj, z_fall_m)
    return math.hypot(dx, dy)


def straightness(traj: Trajectory, z_fall_m: float) -> float:
    """Forward progress minus sideways drift, thesis eq. 4.1: F = dx - |dy|.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      F in m; negative when the robot drifts more sideways than it advances.
    """
    dx, dy = displacement(traj, z_fall_m)
    return dx - abs(dy)


def fall_penalty(traj: Trajectory, z_fall_m: float, penalty_m: float) -> float:
    """Penalty for falling, the subtracted term of thesis eq. 4.2.

    The thesis subtracts 0.35 m when z < 0.25 m on its V-REP model; the values for
    this model are passed in.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.
      penalty_m: penalty in m (a positive number, to be subtracted from fitness).

    Returns:
      ``penalty_m`` if the trajectory fell, else 0.0.
    """
    return float(penalty_m) if fell(traj, z_fall_m) else 0.0


def accumulative_backwards_sway(traj: Trajectory, z_fall_m: float) -> float:
    """Accumulative Backwards Sway (ABS), thesis eq. 4.3.

    ABS = sum over valid samples i >= 1 of (x_{i-1} - x_i) where x_i < x_{i-1}, else 0,
    with x the forward coordinate of P. The value depends on the sample rate: a finer
    record step resolves more small backward moves (and the noise on top of them), so
    compare ABS only between rollouts recorded with the same ``record_dt``.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      ABS in m (>= 0); 0.0 with fewer than two valid samples.
    """
    x = np.asarray(traj.p_pos)[valid_slice(traj, z_fall_m), 0]
    step = np.diff(x)
    return float(-step[step < 0].sum())


def default_contact_threshold(mass_kg: float) -> float:
    """Default vertical force above which a foot counts as in contact.

    Args:
      mass_kg: total robot mass in kg.

    Returns:
      ``CONTACT_WEIGHT_FRACTION * mass_kg * GRAVITY_M_S2`` (2 % of the weight) in N.
    """
    return CONTACT_WEIGHT_FRACTION * float(mass_kg) * GRAVITY_M_S2


def _zmp_squared_errors(
    traj: Trajectory, z_fall_m: float, contact_threshold_n: float | None
) -> np.ndarray:
    """Squared horizontal ZMP error, one entry per valid sample with foot contact."""
    if contact_threshold_n is None:
        contact_threshold_n = default_contact_threshold(traj.mass_kg)
    s = valid_slice(traj, z_fall_m)
    force_z = np.asarray(traj.foot_force)[s, :, 2]  # (n, 2)
    sole_xy = np.asarray(traj.sole_pos)[s, :, :2]  # (n, 2, 2)
    zmp_xy = np.asarray(traj.zmp)[s, :2]  # (n, 2)
    contact = force_z > contact_threshold_n  # (n, 2) per foot
    num_contact = contact.sum(axis=1)
    # Desired ZMP: centre of the support region = mean sole centre of loaded feet.
    sole_sum = np.where(contact[..., None], sole_xy, 0.0).sum(axis=1)
    # A NaN ZMP despite a loaded foot carries no information; skip such samples.
    use = (num_contact > 0) & np.isfinite(zmp_xy).all(axis=1)
    desired = sole_sum[use] / num_contact[use, None]
    return np.sum((zmp_xy[use] - desired) ** 2, axis=1)


def zmp_error(traj: Trajectory, z_fall_m: float, contact_threshold_n: float | None = None) -> float:
    """RMS horizontal distance between the ZMP and the centre of the support region.

    The desired ZMP of thesis eq. 2.5 is taken as the mean of the sole centres
    (``sole_pos`` x, y) of the feet in contact: the loaded sole in single support,
    the midpoint of both soles in double support. A foot is in contact when its
    vertical ground force ``foot_force[..., 2]`` exceeds ``contact_threshold_n``.
    Valid samples with no foot in contact (or a NaN ZMP) are skipped.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.
      contact_threshold_n: contact force threshold in N; None means
        ``default_contact_threshold(traj.mass_kg)``, 2 % of the robot's weight.

    Returns:
      RMS error in m, or NaN when no valid sample has a foot in contact.
    """
    sq = _zmp_squared_errors(traj, z_fall_m, contact_threshold_n)
    return float(np.sqrt(sq.mean())) if sq.size else math.nan


def zmp_fitness(
    traj: Trajectory, z_fall_m: float, contact_threshold_n: float | None = None
) -> float:
    """ZMP fitness in the form of thesis eq. 2.5: F = 1 / sum_i |zmp_i - desired_i|^2.

    Uses the same samples and desired point as ``zmp_error``.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.
      contact_threshold_n: contact force threshold in N; None means 2 % of the weight.

    Returns:
      F in 1/m^2 (larger is more stable); inf when the sum is 0 over at least one
      supported sample; 0.0 when no valid sample has a foot in contact (no support
      phase earns no stability credit).
    """
    sq = _zmp_squared_errors(traj, z_fall_m, contact_threshold_n)
    if sq.size == 0:
        return 0.0
    total = float(sq.sum())
    return math.inf if total == 0.0 else 1.0 / total


def energy(traj: Trajectory, z_fall_m: float) -> float:
    """Mechanical work of the servos over the valid samples.

    E = integral of sum_i |torque_i * qvel_i| dt, by the trapezoid rule on ``time_s``.
    Absolute power counts negative (braking) work as spent too, as servos do.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      Work in J (>= 0); 0.0 with fewer than two valid samples.
    """
    s = valid_slice(traj, z_fall_m)
    t = np.asarray(traj.time_s, dtype=float)[s]
    if t.shape[0] < 2:
        return 0.0
    power_w = np.abs(np.asarray(traj.torque)[s] * np.asarray(traj.qvel)[s]).sum(axis=1)
    return float(np.sum(0.5 * (power_w[1:] + power_w[:-1]) * np.diff(t)))


def cycle_continuity(values_rad: np.ndarray) -> float:
    """Wrap-around jump of a cyclic gait (the thesis' smooth-transition criterion).

    When a gait cycle repeats, each motor jumps from its last value back to its first.
    This is the mean over motors of that jump, |v[:, -1] - v[:, 0]|; 0 means the
    cycle closes on itself.

    Args:
      values_rad: (num_motors, num_timestamps) joint angles of one cycle in rad.

    Returns:
      Mean absolute end-to-start mismatch in rad (>= 0).

    Raises:
      ValueError: if ``values_rad`` is not 2-D or has no motors or timestamps.
    """
    v = np.asarray(values_rad, dtype=float)
    if v.ndim != 2 or v.shape[0] == 0 or v.shape[1] == 0:
        raise ValueError(f"values_rad must be (num_motors, num_timestamps), got shape {v.shape}")
    return float(np.mean(np.abs(v[:, -1] - v[:, 0])))


def _yaw(traj: Trajectory, z_fall_m: float) -> np.ndarray:
    """Unwrapped heading of the torso in rad over the valid samples, (n,).

    The torso's forward (x) axis projected on the floor: the first column of its rotation
    matrix, angle atan2(R_yx, R_xx); counter-clockwise seen from above is positive.
    """
    q = np.asarray(traj.torso_quat)[valid_slice(traj, z_fall_m)]
    if q.shape[0] == 0:
        return np.zeros(0)
    w, x, y, z = q.T
    # First column of the rotation matrix: the torso's x axis in the world.
    return np.unwrap(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))


def heading_change(traj: Trajectory, z_fall_m: float) -> float:
    """How far the robot turned, from its torso's heading, over the valid samples.

    The heading is the direction of the torso's forward (x) axis projected on the floor,
    unwrapped over time, so several full turns add up. Positive = turned left
    (counter-clockwise seen from above); the thesis' original gait turned right.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      Heading change in degrees; 0 with fewer than 2 samples.
    """
    yaw = _yaw(traj, z_fall_m)
    if yaw.shape[0] < 2:
        return 0.0
    return float(np.degrees(yaw[-1] - yaw[0]))


def body_displacement(traj: Trajectory, z_fall_m: float) -> tuple[float, float]:
    """Horizontal path of P accumulated in the torso's own heading frame.

    Each step dp = p_pos[k, :2] - p_pos[k - 1, :2] between consecutive valid samples is
    rotated by -yaw, yaw being the heading of ``heading_change`` at the step's midpoint
    (the mean of the unwrapped yaw at k - 1 and k), and the steps are summed. Forward is
    the component along the heading, lateral the one to its left. A robot that never
    turns gets (dx, dy) of ``displacement``; one walking a circle at constant speed gets
    its arc length forward (the sum of the chords, each parallel to the heading at its
    midpoint) and 0 lateral.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      (forward, lateral) in m; forward < 0 walks backward, lateral > 0 steps to the left
      (counter-clockwise positive, as ``heading_change``); (0.0, 0.0) with fewer than
      two valid samples.
    """
    p = np.asarray(traj.p_pos)[valid_slice(traj, z_fall_m), :2]
    if p.shape[0] < 2:
        return 0.0, 0.0
    yaw = _yaw(traj, z_fall_m)
    mid = 0.5 * (yaw[1:] + yaw[:-1])  # heading at each step's midpoint
    c, s = np.cos(mid), np.sin(mid)
    step = np.diff(p, axis=0)  # (n - 1, 2) world-frame steps
    forward = np.sum(c * step[:, 0] + s * step[:, 1])
    lateral = np.sum(-s * step[:, 0] + c * step[:, 1])
    return float(forward), float(lateral)


def _valid_span(traj: Trajectory, z_fall_m: float) -> float:
    """time_s[last valid] - time_s[0] in s; 0.0 with fewer than two valid samples."""
    t = np.asarray(traj.time_s, dtype=float)[valid_slice(traj, z_fall_m)]
    return float(t[-1] - t[0]) if t.shape[0] >= 2 else 0.0


def _per_second(value: float, span_s: float) -> float:
    """value / span_s, 0.0 for an empty span (a rollout without duration has no rate)."""
    return float(value / span_s) if span_s != 0.0 else 0.0


def forward_speed(traj: Trajectory, z_fall_m: float) -> float:
    """Speed along the torso's heading: forward ``body_displacement`` over the valid time.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      Speed in m/s (negative = backward), over time_s[last valid] - time_s[0]; 0.0 when
      that span is 0 or there are fewer than two valid samples.
    """
    return _per_second(body_displacement(traj, z_fall_m)[0], _valid_span(traj, z_fall_m))


def lateral_speed(traj: Trajectory, z_fall_m: float) -> float:
    """Sideways speed in the torso's frame: lateral ``body_displacement`` over the valid time.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      Speed in m/s (positive = to the robot's left); 0.0 when the valid time span is 0
      or there are fewer than two valid samples.
    """
    return _per_second(body_displacement(traj, z_fall_m)[1], _valid_span(traj, z_fall_m))


def turn_rate(traj: Trajectory, z_fall_m: float) -> float:
    """Mean turning rate: ``heading_change`` over the valid time.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.

    Returns:
      Rate in deg/s (positive = turning left, counter-clockwise from above); 0.0 when
      the valid time span is 0 or there are fewer than two valid samples.
    """
    return _per_second(heading_change(traj, z_fall_m), _valid_span(traj, z_fall_m))


def _json_float(value: float) -> float | None:
    """A plain float, or None where it is not finite (JSON has no NaN or inf)."""
    value = float(value)
    return value if math.isfinite(value) else None


def compute_metrics(traj: Trajectory, z_fall_m: float, penalty_m: float) -> dict[str, Any]:
    """All scalar metrics of one rollout, as a JSON-serialisable dict.

    Args:
      traj: the rollout.
      z_fall_m: fall height of P in m.
      penalty_m: fall penalty in m (see ``fall_penalty``).

    Returns:
      Dict with keys distance_m, dx_m, dy_m, straightness_m, fell, time_to_fall_s,
      fall_penalty_m, abs_m, zmp_error_m, energy_j, heading_change_deg, forward_speed_m_s,
      lateral_speed_m_s, turn_rate_deg_s (``forward_speed``, ``lateral_speed``,
      ``turn_rate``), mass_kg, cycles, sim_time_s, unstable, error. Values are plain
      Python floats, an int (cycles), bools, a str (error) or None: time_to_fall_s is
      None without a fall, zmp_error_m is None without foot contact, and any other
      non-finite float (possible only on corrupt input) is None as well.
    """
    dx, dy = displacement(traj, z_fall_m)
    t_fall = time_to_fall(traj, z_fall_m)
    return {
        "distance_m": _json_float(euclidean_distance(traj, z_fall_m)),
        "dx_m": _json_float(dx),
        "dy_m": _json_float(dy),
        "straightness_m": _json_float(straightness(traj, z_fall_m)),
        "fell": t_fall is not None,
        "time_to_fall_s": None if t_fall is None else _json_float(t_fall),
        "fall_penalty_m": _json_float(fall_penalty(traj, z_fall_m, penalty_m)),
        "abs_m": _json_float(accumulative_backwards_sway(traj, z_fall_m)),
        "zmp_error_m": _json_float(zmp_error(traj, z_fall_m)),
        "energy_j": _json_float(energy(traj, z_fall_m)),
        "heading_change_deg": _json_float(heading_change(traj, z_fall_m)),
        "forward_speed_m_s": _json_float(forward_speed(traj, z_fall_m)),
        "lateral_speed_m_s": _json_float(lateral_speed(traj, z_fall_m)),
        "turn_rate_deg_s": _json_float(turn_rate(traj, z_fall_m)),
        "mass_kg": _json_float(traj.mass_kg),
        "cycles": int(traj.num_cycles),
        "sim_time_s": _json_float(traj.duration_s),
        "unstable": bool(traj.unstable),
        "error": None if traj.error is None else str(traj.error),
    }


def walked_time(metrics: dict[str, Any]) -> float | None:
    """Simulated time the robot walked: up to its fall, else the whole recording, in s.

    Args:
      metrics: ``compute_metrics`` of the rollout.
    """
    return metrics["time_to_fall_s"] if metrics["fell"] else metrics["sim_time_s"]


def speed_m_s(metrics: dict[str, Any]) -> float | None:
    """Walking speed: dx over the simulated time up to the fall (the whole run if it stood).

    The one definition of a gait's speed (``evogait simulate --duration``, the metrics of
    a timed scenario, ``robust.robustness``).

    Args:
      metrics: ``compute_metrics`` of the rollout.

    Returns:
      Speed in m/s; None without a finite dx or with no simulated time.
    """
    dx, time_s = metrics["dx_m"], walked_time(metrics)
    return _json_float(dx / time_s) if dx is not None and time_s else None


def play_time(traj: Trajectory) -> float:
    """Gait time the rollout was to cover in s: ``Scenario.duration_s``, else cycles x period.

    A fall ends the walk early but not this time: the per-unit-time fitness divides by it.
    """
    play = traj.extra.get("play_s")  # 0.0 is a time played, not a missing one
    return float(play) if play is not None else float(traj.num_cycles * traj.period_s)


MetricFn = Callable[["Trajectory", float], float]

# Scalar metrics with the common signature f(traj, z_fall_m) -> float.
METRICS: dict[str, MetricFn] = {
    "distance": euclidean_distance,
    "straightness": straightness,
    "abs": accumulative_backwards_sway,
    "zmp_error": zmp_error,
    "zmp_fitness": zmp_fitness,
    "energy": energy,
    "heading_change": heading_change,
    "forward_speed": forward_speed,
    "lateral_speed": lateral_speed,
    "turn_rate": turn_rate,
}
