"""Tests for evogait.metrics on hand-made trajectories with hand-computed values."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from evogait import metrics
from evogait.sim.trajectory import Trajectory

Z_FALL = 0.15  # m
PENALTY = 0.2  # m
MASS = 1.7  # kg


def make_traj(
    p_pos: np.ndarray,
    time_s: np.ndarray | None = None,
    dt: float = 0.1,
    **overrides: object,
) -> Trajectory:
    """Trajectory along P path p_pos; arrays not given are zeros (cop, zmp: NaN)."""
    p_pos = np.asarray(p_pos, dtype=float)
    n = p_pos.shape[0]
    fields: dict[str, object] = {
        "time_s": np.arange(n) * dt if time_s is None else np.asarray(time_s, float),
        "p_pos": p_pos,
        "torso_quat": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        "qpos": np.zeros((n, 18)),
        "qvel": np.zeros((n, 18)),
        "torque": np.zeros((n, 18)),
        "target": np.zeros((n, 18)),
        "foot_force": np.zeros((n, 2, 3)),
        "cop": np.full((n, 2, 3), np.nan),
        "zmp": np.full((n, 3), np.nan),
        "sole_pos": np.zeros((n, 2, 3)),
        "period_s": 1.0,
        "num_cycles": 3,
        "mass_kg": MASS,
    }
    fields.update(overrides)
    return Trajectory(**fields)  # type: ignore[arg-type]


def path(x: list[float], y: list[float] | None = None, z: float = 0.3) -> np.ndarray:
    """(N, 3) P path at constant height z unless overwritten."""
    n = len(x)
    return np.column_stack([x, np.zeros(n) if y is None else y, np.full(n, z)])


def cut(traj: Trajectory, n: int) -> Trajectory:
    """The first n samples of traj (what a rollout stopped at sample n - 1 returns)."""
    arrays = {
        f.name: getattr(traj, f.name)[:n]
        for f in dataclasses.fields(traj)
        if isinstance(getattr(traj, f.name), np.ndarray)
    }
    return dataclasses.replace(traj, **arrays)


# --- displacement, distance, straightness --------------------------------------------


def test_straight_walk_constant_speed():
    # 0.05 m/s forward, 0.02 m/s to the right, 11 samples over 1 s.
    t = np.linspace(0.0, 1.0, 11)
    traj = make_traj(path(list(0.05 * t), list(-0.02 * t)), time_s=t)
    dx, dy = metrics.displacement(traj, Z_FALL)
    assert dx == pytest.approx(0.05)
    assert dy == pytest.approx(-0.02)
    assert metrics.euclidean_distance(traj, Z_FALL) == pytest.approx(math.sqrt(0.05**2 + 0.02**2))
    assert metrics.straightness(traj, Z_FALL) == pytest.approx(0.03)
    assert not metrics.fell(traj, Z_FALL)
    assert metrics.fall_index(traj, Z_FALL) is None
    assert metrics.time_to_fall(traj, Z_FALL) is None
    assert metrics.fall_penalty(traj, Z_FALL, PENALTY) == 0.0
    # Monotone forward walk: no backward sway.
    assert metrics.accumulative_backwards_sway(traj, Z_FALL) == 0.0


def test_displacement_relative_to_start():
    traj = make_traj(path([1.0, 1.5, 4.0], [2.0, 2.0, -2.0]))
    assert metrics.displacement(traj, Z_FALL) == pytest.approx((3.0, -4.0))
    assert metrics.euclidean_distance(traj, Z_FALL) == pytest.approx(5.0)
    assert metrics.straightness(traj, Z_FALL) == pytest.approx(-1.0)


# --- backwards sway ------------------------------------------------------------------


def test_accumulative_backwards_sway_thesis_signal():
    traj = make_traj(path([0.0, 0.1, 0.05, 0.2, 0.15, 0.15, 0.3]))
    # Backward steps: 0.1 -> 0.05 and 0.2 -> 0.15; the flat step adds nothing.
    assert metrics.accumulative_backwards_sway(traj, Z_FALL) == pytest.approx(0.1)


def test_accumulative_backwards_sway_ignores_y():
    traj = make_traj(path([0.0, 0.1, 0.2], [0.0, -0.3, 0.1]))
    assert metrics.accumulative_backwards_sway(traj, Z_FALL) == 0.0


# --- falls ---------------------------------------------------------------------------


def _falling_traj() -> Trajectory:
    """Walks forward, falls at sample 3 (z = 0.1 < 0.15), then keeps sliding."""
    x = [0.0, 0.1, 0.05, 0.2, 0.5, 0.4, 0.9]
    y = [0.0, 0.01, 0.02, 0.03, 0.2, 0.3, 0.5]
    p = path(x, y)
    p[:, 2] = [0.3, 0.29, 0.2, 0.1, 0.05, 0.3, 0.02]  # back above the limit at 5
    n = len(x)
    torque = np.zeros((n, 18))
    qvel = np.zeros((n, 18))
    torque[:, 0] = 1.0
    qvel[:, 0] = [1.0, 1.0, 1.0, 1.0, 50.0, 50.0, 50.0]  # large work after the fall
    force = np.zeros((n, 2, 3))
    force[:, 0, 2] = 10.0  # right foot loaded throughout
    sole = np.zeros((n, 2, 3))
    zmp = np.zeros((n, 3))
    zmp[:, 0] = [0.01, 0.01, 0.01, 0.01, 1.0, 1.0, 1.0]  # huge error after the fall
    return make_traj(p, torque=torque, qvel=qvel, foot_force=force, sole_pos=sole, zmp=zmp)


def test_fall_index_and_time():
    traj = _falling_traj()
    assert metrics.fall_index(traj, Z_FALL) == 3
    assert metrics.time_to_fall(traj, Z_FALL) == pytest.approx(0.3)
    assert metrics.fell(traj, Z_FALL)
    assert metrics.valid_slice(traj, Z_FALL) == slice(0, 4)
    assert metrics.fall_penalty(traj, Z_FALL, PENALTY) == PENALTY


def test_fall_threshold_is_strict():
    traj = make_traj(path([0.0, 0.1], z=Z_FALL))
    assert not metrics.fell(traj, Z_FALL)
    assert metrics.valid_slice(traj, Z_FALL) == slice(0, 2)


def test_metrics_truncated_at_fall():
    traj = _falling_traj()
    assert metrics.displacement(traj, Z_FALL) == pytest.approx((0.2, 0.03))
    assert metrics.straightness(traj, Z_FALL) == pytest.approx(0.17)
    assert metrics.accumulative_backwards_sway(traj, Z_FALL) == pytest.approx(0.05)
    assert metrics.energy(traj, Z_FALL) == pytest.approx(0.3)  # 1 W for 0.3 s
    assert metrics.zmp_error(traj, Z_FALL) == pytest.approx(0.01)


def test_full_and_stopped_rollout_agree():
    traj = _falling_traj()
    stopped = cut(traj, 4)  # rollout stopped at the fall sample
    for name, fn in metrics.METRICS.items():
        assert fn(traj, Z_FALL) == pytest.approx(fn(stopped, Z_FALL)), name
    full = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    short = metrics.compute_metrics(stopped, Z_FALL, PENALTY)
    # sim_time_s is the length of the record, the one key that differs.
    assert full.pop("sim_time_s") == pytest.approx(0.6)
    assert short.pop("sim_time_s") == pytest.approx(0.3)
    assert full == pytest.approx(short)


def test_fall_penalty_uses_given_value():
    traj = _falling_traj()
    assert metrics.fall_penalty(traj, Z_FALL, 0.35) == 0.35
    assert metrics.fall_penalty(traj, 0.01, 0.35) == 0.0  # never below 0.01 m
    assert metrics.fall_index(traj, 0.03) == 6  # first below 0.03 m: z = 0.02


# --- ZMP -----------------------------------------------------------------------------


def _zmp_traj() -> Trajectory:
    """Four samples: single support, double support, airborne, light left contact."""
    n = 4
    sole = np.zeros((n, 2, 3))
    sole[:, 0] = [0.1, -0.05, 0.0]  # right
    sole[:, 1] = [0.1, 0.05, 0.0]  # left
    force = np.zeros((n, 2, 3))
    zmp = np.full((n, 3), np.nan)
    # 0: right foot only; ZMP 0.03 m in front of the right sole centre.
    force[0, 0, 2] = 10.0
    zmp[0] = [0.13, -0.05, 0.0]
    # 1: both feet; desired = midpoint (0.1, 0); ZMP 0.04 m to the left of it.
    force[1, :, 2] = 5.0
    zmp[1] = [0.1, 0.04, 0.0]
    # 2: airborne; skipped (NaN ZMP, no force).
    # 3: left foot carries 0.1 N, below 2 % of 1.7 kg * 9.81 = 0.3335 N.
    force[3, 0, 2] = 10.0
    force[3, 1, 2] = 0.1
    zmp[3] = [0.1, -0.05, 0.0]
    return make_traj(path([0.0] * n), foot_force=force, sole_pos=sole, zmp=zmp)


def test_default_contact_threshold():
    assert metrics.default_contact_threshold(MASS) == pytest.approx(0.02 * 1.7 * 9.81)


def test_zmp_error_single_double_airborne():
    traj = _zmp_traj()
    # Errors 0.03, 0.04, (skipped), 0.0 -> RMS over 3 samples.
    expected = math.sqrt((0.03**2 + 0.04**2 + 0.0) / 3)
    assert metrics.zmp_error(traj, Z_FALL) == pytest.approx(expected)


def test_zmp_error_explicit_threshold():
    traj = _zmp_traj()
    # At 0.05 N the light left foot counts: sample 3 is double support, desired
    # (0.1, 0), so its error is 0.05 m.
    expected = math.sqrt((0.03**2 + 0.04**2 + 0.05**2) / 3)
    got = metrics.zmp_error(traj, Z_FALL, contact_threshold_n=0.05)
    assert got == pytest.approx(expected)


def test_zmp_fitness():
    traj = _zmp_traj()
    # 1 / (0.03^2 + 0.04^2 + 0) = 1 / 0.0025
    assert metrics.zmp_fitness(traj, Z_FALL) == pytest.approx(400.0)


def test_zmp_perfect_is_inf_and_airborne_is_undefined():
    traj = _zmp_traj()
    zmp = traj.zmp.copy()
    zmp[0] = [0.1, -0.05, 0.0]
    zmp[1] = [0.1, 0.0, 0.0]
    perfect = dataclasses.replace(traj, zmp=zmp)
    assert metrics.zmp_error(perfect, Z_FALL) == 0.0
    assert metrics.zmp_fitness(perfect, Z_FALL) == math.inf

    airborne = make_traj(path([0.0, 0.0]))
    assert math.isnan(metrics.zmp_error(airborne, Z_FALL))
    assert metrics.zmp_fitness(airborne, Z_FALL) == 0.0
    assert metrics.compute_metrics(airborne, Z_FALL, PENALTY)["zmp_error_m"] is None


# --- energy --------------------------------------------------------------------------


def test_energy_constant_power():
    t = np.array([0.0, 0.2, 0.5, 1.0])  # uneven steps
    n = t.size
    torque = np.zeros((n, 18))
    qvel = np.zeros((n, 18))
    torque[:, 0], qvel[:, 0] = 2.0, 3.0  # 6 W
    torque[:, 1], qvel[:, 1] = -1.0, 2.0  # |-2| = 2 W
    traj = make_traj(path([0.0] * n), time_s=t, torque=torque, qvel=qvel)
    assert metrics.energy(traj, Z_FALL) == pytest.approx(8.0)


def test_energy_trapezoid_linear_power():
    t = np.array([0.0, 1.0, 2.0])
    torque = np.ones((3, 18))
    qvel = np.zeros((3, 18))
    qvel[:, 0] = [0.0, 1.0, 2.0]  # power ramps 0 -> 2 W: 2 J
    traj = make_traj(path([0.0] * 3), time_s=t, torque=torque, qvel=qvel)
    assert metrics.energy(traj, Z_FALL) == pytest.approx(2.0)


# --- cycle continuity ----------------------------------------------------------------


def test_cycle_continuity():
    values = np.array(
        [
            [0.0, 0.5, 0.2],  # jump 0.2
            [1.0, 0.0, 1.0],  # jump 0.0
            [-0.3, 0.1, 0.3],  # jump 0.6
        ]
    )
    assert metrics.cycle_continuity(values) == pytest.approx(0.8 / 3)


def test_cycle_continuity_closed_cycle_and_bad_shape():
    assert metrics.cycle_continuity(np.ones((18, 7))) == 0.0
    with pytest.raises(ValueError):
        metrics.cycle_continuity(np.zeros(5))


# --- heading ---------------------------------------------------------------------


def test_heading_change_adds_up_full_turns_and_ignores_tilt():
    # Yaw of 0 -> 170 -> 350 -> 530 degrees about z (two wraps through +-180), with the
    # torso also pitched 10 degrees forward (yaw is read from the projected x axis).
    yaw = np.deg2rad([0.0, 170.0, 350.0, 530.0])
    pitch = np.deg2rad(10.0)
    qz = np.column_stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)])
    qy = np.array([np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0])

    def mul(a, b):
        w1, x1, y1, z1 = a
        w2, x2, y2, z2 = b
        return [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]

    quat = np.array([mul(q, qy) for q in qz])
    traj = make_traj(path([0.0, 0.1, 0.2, 0.3]), torso_quat=quat)
    assert metrics.heading_change(traj, Z_FALL) == pytest.approx(530.0)
    # Turning right is negative.
    right = make_traj(path([0.0, 0.1]), torso_quat=np.array([[1, 0, 0, 0], qz[1] * [1, 0, 0, -1]]))
    assert metrics.heading_change(right, Z_FALL) == pytest.approx(-170.0)


# --- compute_metrics -----------------------------------------------------------------

KEYS = {
    "distance_m",
    "dx_m",
    "dy_m",
    "straightness_m",
    "fell",
    "time_to_fall_s",
    "fall_penalty_m",
    "abs_m",
    "zmp_error_m",
    "energy_j",
    "heading_change_deg",
    "forward_speed_m_s",
    "lateral_speed_m_s",
    "turn_rate_deg_s",
    "mass_kg",
    "cycles",
    "sim_time_s",
    "unstable",
    "error",
}


def _check_plain(result: dict) -> None:
    assert set(result) == KEYS
    for key, value in result.items():
        assert value is None or type(value) in (float, int, bool, str), key
    assert type(result["fell"]) is bool
    assert type(result["unstable"]) is bool
    json.dumps(result, allow_nan=False)


def test_compute_metrics_values_and_types():
    result = metrics.compute_metrics(_falling_traj(), Z_FALL, PENALTY)
    _check_plain(result)
    assert result["fell"] is True
    assert result["time_to_fall_s"] == pytest.approx(0.3)
    assert result["fall_penalty_m"] == PENALTY
    assert result["dx_m"] == pytest.approx(0.2)
    assert result["dy_m"] == pytest.approx(0.03)
    assert result["distance_m"] == pytest.approx(math.hypot(0.2, 0.03))
    assert result["straightness_m"] == pytest.approx(0.17)
    assert result["abs_m"] == pytest.approx(0.05)
    assert result["zmp_error_m"] == pytest.approx(0.01)
    assert result["energy_j"] == pytest.approx(0.3)
    # Never turns: the body frame is the world's, over the 0.3 s up to the fall.
    assert result["forward_speed_m_s"] == pytest.approx(0.2 / 0.3)
    assert result["lateral_speed_m_s"] == pytest.approx(0.03 / 0.3)
    assert result["turn_rate_deg_s"] == 0.0
    assert result["mass_kg"] == MASS
    assert result["cycles"] == 3
    assert result["sim_time_s"] == pytest.approx(0.6)
    assert result["unstable"] is False
    assert result["error"] is None


def test_compute_metrics_no_fall():
    result = metrics.compute_metrics(make_traj(path([0.0, 0.1])), Z_FALL, PENALTY)
    _check_plain(result)
    assert result["fell"] is False
    assert result["time_to_fall_s"] is None
    assert result["fall_penalty_m"] == 0.0


def test_single_sample_trajectory():
    traj = make_traj(path([0.3]))
    assert metrics.displacement(traj, Z_FALL) == (0.0, 0.0)
    assert metrics.accumulative_backwards_sway(traj, Z_FALL) == 0.0
    assert metrics.energy(traj, Z_FALL) == 0.0
    result = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    _check_plain(result)
    assert result["distance_m"] == 0.0
    assert result["sim_time_s"] == 0.0


def test_empty_trajectory():
    traj = make_traj(np.zeros((0, 3)))
    assert metrics.fall_index(traj, Z_FALL) is None
    result = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    _check_plain(result)
    assert result["distance_m"] == 0.0


def test_unstable_trajectory_does_not_raise():
    traj = dataclasses.replace(_falling_traj(), unstable=True, error="physics_unstable")
    result = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    _check_plain(result)
    assert result["unstable"] is True
    assert result["error"] == "physics_unstable"
    assert result["dx_m"] == pytest.approx(0.2)


def test_corrupt_values_stay_json_safe():
    # A NaN that slipped into the record must not break json.dumps(allow_nan=False).
    traj = make_traj(path([0.0, 0.1, 0.2]))
    traj.p_pos[2, 0] = np.nan
    result = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    _check_plain(result)
    assert result["dx_m"] is None


# --- registry ------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(metrics.METRICS))
def test_registry_returns_float(name):
    fn = metrics.METRICS[name]
    for traj in (_falling_traj(), _zmp_traj(), make_traj(path([0.0]))):
        assert isinstance(fn(traj, Z_FALL), float)


# --- speed and fitness per unit time (issue 13) ------------------------------------


def test_speed_and_the_speed_fitness_by_hand():
    from evogait.fitness import FitnessConfig, fitness_of

    # 0.05 m/s forward, 0.01 m/s sideways over 2 s, planned play time 4 s; falls at 2 s.
    t = np.linspace(0.0, 2.0, 21)
    pos = path(list(0.05 * t), list(0.01 * t))
    pos[-1, 2] = 0.1  # below Z_FALL at the last sample
    traj = make_traj(pos, time_s=t, extra={"play_s": 4.0, "timed": True})
    m = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    assert metrics.walked_time(m) == pytest.approx(2.0)
    assert metrics.speed_m_s(m) == pytest.approx(0.05)  # dx / time walked
    assert metrics.play_time(traj) == 4.0
    m["play_s"] = metrics.play_time(traj)
    # (dx - |dy| - fall penalty) / T: the fall costs its penalty per second of play time.
    f = fitness_of(m, 0.0, FitnessConfig(distance="speed"))
    assert f == pytest.approx((0.1 - 0.02 - PENALTY) / 4.0)
    # Without extra: cycles x period is the play time (3 x 1 s here).
    assert metrics.play_time(make_traj(pos, time_s=t)) == 3.0


def test_the_direction_of_the_straightness_by_hand():
    """[fitness] direction: progress that way along the start heading less the drift across
    it (issue 21's steering gaits); 'forward' is eq. 4.1 as the metrics computed it."""
    from evogait.fitness import FitnessConfig, fitness_of

    t = np.linspace(0.0, 2.0, 21)
    traj = make_traj(path(list(-0.04 * t), list(0.01 * t)), time_s=t)  # back and left
    m = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    m["play_s"] = 2.0
    dx, dy = -0.08, 0.02
    expected = {
        "forward": dx - abs(dy),
        "backward": -dx - abs(dy),
        "left": dy - abs(dx),
        "right": -dy - abs(dx),
    }
    for direction, d in expected.items():
        cfg = FitnessConfig(direction=direction)
        assert fitness_of(m, 0.0, cfg) == pytest.approx(d, abs=1e-12), direction
        speed = FitnessConfig(direction=direction, distance="speed")
        assert fitness_of(m, 0.0, speed) == pytest.approx(d / 2.0, abs=1e-12), direction
    assert fitness_of(m, 0.0, FitnessConfig()) == m["straightness_m"]  # bit for bit
