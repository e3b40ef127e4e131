"""Body-frame motion descriptors (issue 21): forward and lateral speed in the torso's own
heading frame and the turn rate, on hand-built trajectories with hand-computed values,
their median over randomised trials, and one real MuJoCo rollout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evogait import metrics
from evogait.robust.aggregate import merge_trial_metrics
from test_metrics import PENALTY, Z_FALL, cut, make_traj, path


def yaw_quat(yaw_rad: np.ndarray | float, pitch_rad: float = 0.0) -> np.ndarray:
    """(N, 4) torso quaternions (w, x, y, z): yaw about z, then pitch about the body's y."""
    yaw = np.atleast_1d(np.asarray(yaw_rad, dtype=float))
    qz = np.column_stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)])
    c, s = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    # qz * (c, 0, s, 0), written out.
    w, x, y, z = qz.T
    return np.column_stack([w * c - y * s, x * c + z * s, w * s + y * c, z * c - x * s])


def descriptors(traj, z_fall_m: float = Z_FALL) -> tuple[float, float, float]:
    """(forward m/s, lateral m/s, turn deg/s) of traj."""
    return (
        metrics.forward_speed(traj, z_fall_m),
        metrics.lateral_speed(traj, z_fall_m),
        metrics.turn_rate(traj, z_fall_m),
    )


def test_descriptor_keys_are_metrics_keys_in_repertoire_order():
    assert metrics.DESCRIPTOR_KEYS == ("forward_speed_m_s", "turn_rate_deg_s", "lateral_speed_m_s")
    m = metrics.compute_metrics(make_traj(path([0.0, 0.1])), Z_FALL, PENALTY)
    assert set(metrics.DESCRIPTOR_KEYS) <= set(m)


# --- straight lines and sidesteps -----------------------------------------------------


def test_straight_line_along_a_rotated_heading():
    # Facing 30 degrees left of world x, walking 0.05 m/s along that heading for 2 s.
    heading = math.radians(30.0)
    t = np.linspace(0.0, 2.0, 21)
    d = 0.05 * t
    traj = make_traj(
        path(list(d * math.cos(heading)), list(d * math.sin(heading))),
        time_s=t,
        torso_quat=yaw_quat(np.full(t.size, heading)),
    )
    forward, lateral = metrics.body_displacement(traj, Z_FALL)
    assert forward == pytest.approx(0.1)  # the path length
    assert lateral == pytest.approx(0.0, abs=1e-15)
    assert descriptors(traj) == pytest.approx((0.05, 0.0, 0.0), abs=1e-15)
    # In world coordinates the same walk is mostly dx with some dy.
    assert metrics.displacement(traj, Z_FALL) == pytest.approx((0.1 * 0.75**0.5, 0.05))


def test_without_turning_it_is_dx_dy_and_a_tilted_torso_does_not_count():
    x = [0.0, 0.03, 0.01, 0.08, 0.12]
    y = [0.0, -0.02, 0.01, 0.0, -0.03]
    upright = make_traj(path(x, y))
    pitched = make_traj(path(x, y), torso_quat=yaw_quat(np.zeros(5), math.radians(15.0)))
    for traj in (upright, pitched):
        assert metrics.body_displacement(traj, Z_FALL) == pytest.approx((0.12, -0.03))
        assert metrics.body_displacement(traj, Z_FALL) == pytest.approx(
            metrics.displacement(traj, Z_FALL)
        )
        # 0.4 s from the first to the last sample.
        assert descriptors(traj) == pytest.approx((0.3, -0.075, 0.0))


def test_sidesteps_are_lateral_only_left_positive():
    t = np.linspace(0.0, 2.0, 11)
    # Facing world +y: its left is world -x. 0.02 m/s that way = a left sidestep.
    left = make_traj(
        path(list(-0.02 * t), [0.0] * t.size), time_s=t, torso_quat=yaw_quat(np.full(11, np.pi / 2))
    )
    assert metrics.body_displacement(left, Z_FALL) == pytest.approx((0.0, 0.04), abs=1e-15)
    assert descriptors(left) == pytest.approx((0.0, 0.02, 0.0), abs=1e-15)
    # Facing world x, moving to world -y: a right sidestep.
    right = make_traj(path([0.0] * t.size, list(-0.02 * t)), time_s=t)
    assert descriptors(right) == pytest.approx((0.0, -0.02, 0.0), abs=1e-15)


def test_walking_backward_is_negative_forward():
    t = np.linspace(0.0, 1.0, 11)
    heading = math.radians(-120.0)
    d = -0.03 * t  # against the heading
    traj = make_traj(
        path(list(d * math.cos(heading)), list(d * math.sin(heading))),
        time_s=t,
        torso_quat=yaw_quat(np.full(t.size, heading)),
    )
    assert descriptors(traj) == pytest.approx((-0.03, 0.0, 0.0), abs=1e-15)


# --- circles --------------------------------------------------------------------------


def circle(speed_m_s: float, rate_deg_s: float, duration_s: float, dt: float):
    """P walking a circle at constant speed, its heading the tangent (yaw = rate * t)."""
    t = np.arange(round(duration_s / dt) + 1) * dt
    w = math.radians(rate_deg_s)
    r = speed_m_s / w  # signed: negative turns right
    yaw = w * t
    return make_traj(
        path(list(r * np.sin(yaw)), list(r * (1 - np.cos(yaw)))), time_s=t, torso_quat=yaw_quat(yaw)
    )


@pytest.mark.parametrize("rate_deg_s", [20.0, -20.0, 60.0])
def test_a_circle_at_constant_speed_is_its_arc_length_forward(rate_deg_s):
    # 0.1 m/s for 27 s: 2.7 m of arc; at 60 deg/s that is 4.5 turns, wrapping +-180 deg
    # nine times (the midpoint heading must come from the unwrapped yaw).
    dt, duration = 0.1, 27.0
    traj = circle(0.1, rate_deg_s, duration, dt)
    forward, lateral = metrics.body_displacement(traj, Z_FALL)
    # Each step is a chord 2 r sin(w dt / 2), parallel to the heading at its midpoint.
    w = math.radians(abs(rate_deg_s))
    chords = round(duration / dt) * 2 * (0.1 / w) * math.sin(w * dt / 2)
    assert forward == pytest.approx(chords, rel=1e-9)
    # Chord vs arc: a relative (w dt)^2 / 24 short, 4e-4 at 60 deg/s and 0.1 s.
    assert forward == pytest.approx(2.7, rel=(w * dt) ** 2 / 24 * 1.01)
    assert lateral == pytest.approx(0.0, abs=1e-9)
    assert metrics.heading_change(traj, Z_FALL) == pytest.approx(rate_deg_s * duration)
    assert descriptors(traj) == pytest.approx((chords / duration, 0.0, rate_deg_s), abs=1e-9)
    # The world displacement knows nothing of the walk: a full turn ends where it began.
    if rate_deg_s == 60.0:
        assert math.hypot(*metrics.displacement(traj, Z_FALL)) == pytest.approx(2 * 0.1 / w)


def test_turning_on_the_spot():
    t = np.linspace(0.0, 3.0, 31)
    traj = make_traj(path([0.0] * 31), time_s=t, torso_quat=yaw_quat(np.radians(-45.0) * t))
    assert descriptors(traj) == pytest.approx((0.0, 0.0, -45.0))


# --- falls and short records ----------------------------------------------------------


def test_a_fall_ends_the_window():
    # 0.1 m/s forward along x, falls at sample 5 (t = 0.5 s), then slides and spins.
    t = np.arange(10) * 0.1
    x = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.5, -0.3, 0.9, 0.2]
    y = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4, -0.6, 0.1, 0.7]
    p = path(x, y)
    p[5:, 2] = 0.05  # below Z_FALL from sample 5
    yaw = np.concatenate([np.zeros(6), np.radians([90.0, 200.0, 10.0, -80.0])])
    traj = make_traj(p, time_s=t, torso_quat=yaw_quat(yaw))
    assert metrics.fall_index(traj, Z_FALL) == 5
    assert metrics.body_displacement(traj, Z_FALL) == pytest.approx((0.05, 0.0))
    # The step into the fall sample counts; the time is the 0.5 s up to it.
    assert descriptors(traj) == pytest.approx((0.1, 0.0, 0.0))
    assert descriptors(cut(traj, 6)) == descriptors(traj)
    m = metrics.compute_metrics(traj, Z_FALL, PENALTY)
    assert (m["forward_speed_m_s"], m["lateral_speed_m_s"], m["turn_rate_deg_s"]) == pytest.approx(
        (0.1, 0.0, 0.0)
    )


def test_zero_or_one_sample_and_a_zero_span_give_zero_rates():
    for traj in (make_traj(np.zeros((0, 3))), make_traj(path([0.3]))):
        assert metrics.body_displacement(traj, Z_FALL) == (0.0, 0.0)
        assert descriptors(traj) == (0.0, 0.0, 0.0)
        m = metrics.compute_metrics(traj, Z_FALL, PENALTY)
        assert [m[k] for k in metrics.DESCRIPTOR_KEYS] == [0.0, 0.0, 0.0]
    # Two samples at the same time: a displacement but no time to make a speed of.
    same_time = make_traj(path([0.0, 0.1]), time_s=np.zeros(2), torso_quat=yaw_quat([0.0, 0.5]))
    assert metrics.body_displacement(same_time, Z_FALL)[0] > 0
    assert descriptors(same_time) == (0.0, 0.0, 0.0)
    # Fallen at sample 0: one valid sample.
    fallen = make_traj(path([0.0, 0.1, 0.2], z=0.05))
    assert descriptors(fallen) == (0.0, 0.0, 0.0)


# --- median over randomised trials ----------------------------------------------------


def test_trials_merge_descriptors_to_their_median_and_the_rest_to_the_mean():
    def trial(dx, fwd, turn, lat):
        return {
            "dx_m": dx,
            "forward_speed_m_s": fwd,
            "turn_rate_deg_s": turn,
            "lateral_speed_m_s": lat,
            "fell": False,
            "sim_steps": 10,
            "fitness": dx,
        }

    trials = [
        trial(0.1, 0.10, 10.0, None),
        trial(0.5, 0.50, -50.0, None),  # the odd variant
        trial(0.3, None, 12.0, None),
        trial(0.2, 0.15, None, None),
    ]
    m = merge_trial_metrics(trials, 0.25, 0.0)
    assert m["dx_m"] == pytest.approx(0.275)  # a mean: (0.1 + 0.5 + 0.3 + 0.2) / 4
    assert m["forward_speed_m_s"] == pytest.approx(0.15)  # median of 0.10, 0.50, 0.15
    assert m["turn_rate_deg_s"] == pytest.approx(10.0)  # median of 10, -50, 12
    assert m["lateral_speed_m_s"] is None  # set on no trial
    assert m["sim_steps"] == 40 and m["trials"] == 4
    # An even count: the mean of the middle two.
    even = [trial(0.0, v, 0.0, v) for v in (0.01, 0.03, 0.02, 0.10)]
    m = merge_trial_metrics(even, 0.0, 0.0)
    assert m["forward_speed_m_s"] == pytest.approx(0.025)
    assert m["lateral_speed_m_s"] == pytest.approx(0.025)
    assert type(m["turn_rate_deg_s"]) is float and m["turn_rate_deg_s"] == 0.0


# --- one real rollout -----------------------------------------------------------------


def _rotated(traj, angle_rad: float):
    """The same rollout seen in a world turned by angle_rad about z."""
    import dataclasses

    c, s = math.cos(angle_rad), math.sin(angle_rad)
    p = traj.p_pos.copy()
    p[:, :2] = traj.p_pos[:, :2] @ np.array([[c, s], [-s, c]])
    qz = yaw_quat(angle_rad)[0]
    w1, x1, y1, z1 = qz
    w2, x2, y2, z2 = traj.torso_quat.T
    quat = np.column_stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )
    return dataclasses.replace(traj, p_pos=p, torso_quat=quat)


def test_the_original_gait_walks_forward_at_about_dx_over_time():
    from evogait.gait import original_gait
    from evogait.score import simulate_and_score
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    # 10 s at 1.7 kg (0.3 s of wall time): the start sway plus most of a walking cycle.
    with Simulator() as sim:
        (s,) = simulate_and_score(sim, [original_gait()], Scenario.for_robot(1.7, duration_s=10.0))
    m, traj, z_fall = s.metrics, s.traj, s.z_fall_m
    assert not m["fell"] and m["sim_time_s"] == pytest.approx(10.0)
    assert abs(m["heading_change_deg"]) < 5.0  # it ends facing where it started
    assert m["turn_rate_deg_s"] == pytest.approx(m["heading_change_deg"] / 10.0)
    # Rotating each step by the torso's yaw psi moves it by 2 |sin(psi / 2)| |dp|, so the
    # body frame and the world frame differ by at most sum_k 2 |sin(psi_k / 2)| |dp_k|.
    # The torso yaws +-6 degrees within a cycle, which bounds |forward - dx| by 2.7 cm;
    # the yaw swings cancel over the cycle and the speeds agree to 5 % (measured 0.3 %).
    yaw = metrics._yaw(traj, z_fall)
    step = np.linalg.norm(np.diff(traj.p_pos[:, :2], axis=0), axis=1)
    bound = np.sum(2 * np.abs(np.sin(0.25 * (yaw[1:] + yaw[:-1]))) * step)
    forward, lateral = metrics.body_displacement(traj, z_fall)
    assert math.hypot(forward - m["dx_m"], lateral - m["dy_m"]) <= bound + 1e-12
    speed = m["dx_m"] / m["sim_time_s"]
    assert speed > 0.005  # it walks forward
    assert m["forward_speed_m_s"] == pytest.approx(speed, rel=0.05)
    assert abs(m["lateral_speed_m_s"]) < 0.2 * speed
    # The descriptors belong to the robot, not to the world's axes.
    turned = _rotated(traj, math.radians(70.0))
    assert descriptors(turned, z_fall) == pytest.approx(descriptors(traj, z_fall), abs=1e-12)
    assert metrics.displacement(turned, z_fall) != pytest.approx(metrics.displacement(traj, z_fall))
