"""The walk check: hand-built contact sequences with hand-counted verdicts, then real
rollouts (the stock forward loop passes, the fast walk of 2026-12-18 bounces, today's
built-in ``fast`` does not), and where the check shows up (``simulate --json``,
``robustness``, the fitness weight).

Sequences are at the physics step of 2.5 ms: 400 steps are a second. A foot is loaded
at 8 N (about half the Type A's weight), unloaded at 0 N.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evogait.walkcheck import BARS, UNLOADED_N, check_of, describe, walk_check

DT = 0.0025
LOAD = 8.0
ROOT = Path(__file__).resolve().parents[1]


def alternating(steps: int = 800, swing: int = 100, double: int = 100) -> np.ndarray:
    """A walk: double support, right swings, double support, left swings, repeated.
    ``swing`` and ``double`` are phase lengths in steps."""
    period = 2 * (swing + double)
    phase = np.arange(steps) % period
    right_up = (phase >= double) & (phase < double + swing)
    left_up = phase >= 2 * double + swing
    return np.stack([np.where(right_up, 0.0, LOAD), np.where(left_up, 0.0, LOAD)], axis=1)


def level(steps: int, z: float = 0.2) -> np.ndarray:
    return np.full(steps, z)


def test_a_walk_passes_with_its_shares_counted_by_hand():
    feet = alternating()  # 800 steps: 2 periods of 400, each foot up 100 of 400 steps
    c = walk_check(feet, level(800), DT)
    assert c["passes"] and c["failed"] == [] and c["shortfall"] == 0.0
    assert c["airborne_share"] == 0.0 and c["airborne_count"] == 0
    assert c["swing_share"] == [0.25, 0.25]
    assert c["height_ratio"] == 1.0
    assert c["steps"] == 800 and c["seconds"] == pytest.approx(2.0)


def test_a_bounce_fails_on_the_share_with_both_feet_off():
    feet = alternating()
    # A bounce at every landing: both feet off for 2 steps (5 ms) 20 times a second.
    bounce_at = np.arange(0, 800, 20)
    for k in bounce_at:
        feet[k : k + 2] = 0.0
    c = walk_check(feet, level(800), DT)
    both_off = np.all(feet < UNLOADED_N, axis=1)
    assert c["airborne_share"] == pytest.approx(both_off.mean())
    assert c["airborne_share"] == pytest.approx(0.10, abs=0.005)  # 80 of 800 steps
    assert c["airborne_count"] == 40 and c["airborne_per_s"] == pytest.approx(20.0)
    assert c["airborne_longest_s"] == pytest.approx(2 * DT)
    assert not c["passes"] and c["failed"] == ["airborne_share"]
    assert c["shortfall"] == pytest.approx((c["airborne_share"] - 0.02) / 0.02)


def test_a_hop_fails_with_its_flights_counted():
    feet = np.full((800, 2), LOAD)
    for start in (100, 300, 500, 700):  # 4 hops, 40 steps (0.1 s) of flight each
        feet[start : start + 40] = 0.0
    c = walk_check(feet, level(800), DT)
    assert c["airborne_share"] == pytest.approx(160 / 800)
    assert c["airborne_count"] == 4 and c["airborne_longest_s"] == pytest.approx(0.1)
    assert c["swing_share"] == [pytest.approx(0.2), pytest.approx(0.2)]  # swing = flight
    assert c["failed"] == ["airborne_share"]


def test_a_kneel_fails_on_the_torso_height():
    feet = alternating()
    height = np.linspace(0.20, 0.15, 800)  # sinks to 75 % of its start
    c = walk_check(feet, height, DT)
    assert c["height_ratio"] == pytest.approx(0.75)
    assert c["failed"] == ["height_ratio"]
    assert c["shortfall"] == pytest.approx((0.80 - 0.75) / 0.80)


def test_a_shuffle_that_never_lifts_a_foot_fails_on_the_swing():
    c = walk_check(np.full((800, 2), LOAD), level(800), DT)
    assert c["swing_share"] == [0.0, 0.0] and c["failed"] == ["swing_share"]
    assert c["shortfall"] == pytest.approx(2.0)  # both feet miss the 20 % bar by all of it


def test_the_bars_are_inclusive():
    # Both feet off exactly 2 % of the time (16 of 800 steps) and each foot up 20 %.
    feet = np.full((800, 2), LOAD)
    feet[:144, 0] = 0.0  # right up 160 steps = 20 %, 16 of them with the left up too
    feet[128:288, 1] = 0.0  # left up 160 steps, overlapping the right's 128..143
    c = walk_check(feet, level(800, 0.2) * np.r_[np.ones(799), 0.8], DT)
    assert c["airborne_share"] == pytest.approx(BARS["airborne_share"])
    assert c["swing_share"] == [pytest.approx(0.18), pytest.approx(0.2)]
    assert c["failed"] == ["swing_share"]  # the right foot is 2 % short; the rest pass
    feet[784:800, 0] = 0.0  # 16 more steps of right swing, the left foot down
    c = walk_check(feet, level(800, 0.2) * np.r_[np.ones(799), 0.8], DT)
    assert c["passes"], c


def test_bad_input_is_refused_and_an_empty_record_fails():
    with pytest.raises(ValueError, match=r"\(M, 2\)"):
        walk_check(np.zeros((10, 3)), np.zeros(10), DT)
    with pytest.raises(ValueError, match="time step"):
        walk_check(np.zeros((10, 2)), np.zeros(10), 0.0)
    c = walk_check(np.zeros((0, 2)), np.zeros(0), DT)
    assert not c["passes"] and set(c["failed"]) == set(BARS)
    nan = alternating()
    nan[5] = np.nan  # a NaN force is no load
    assert walk_check(nan, level(800), DT)["airborne_count"] == 1


def test_describe_names_what_failed():
    c = walk_check(np.full((800, 2), LOAD), level(800), DT)
    assert describe(c).startswith("walk check FAILS on swing_share")
    assert "not measured" in describe(None)


# --- real rollouts -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def rollouts():
    from evogait.gait import load_gait
    from evogait.robot import pose
    from evogait.robot.build import build_model
    from evogait.robot.params import RobotParams
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    names = {
        "fast": "fast",
        "old fast": str(ROOT / "tests" / "data" / "old_builtins" / "fast.json"),
        "stock": str(ROOT / "experiments" / "stock_forward.json"),
    }
    sc = Scenario(robot=RobotParams(mass_kg=1.7), duration_s=10.0)
    z_fall, _ = pose.fall_limits(build_model(sc.robot))
    with Simulator(2) as sim:
        trajs = sim.run([load_gait(s) for s in names.values()], sc)
    return {name: (t, z_fall) for name, t in zip(names, trajs, strict=True)}


def test_the_rollout_records_every_physics_step(rollouts):
    traj, _ = rollouts["stock"]
    assert traj.step_dt_s == DT
    assert traj.step_foot_z.shape == (4001, 2) and traj.step_height.shape == (4001,)
    # The 20 ms samples are every 8th step of the per-step record.
    np.testing.assert_allclose(
        traj.step_foot_z[::8], traj.foot_force[:, :, 2].astype(np.float32), rtol=1e-6
    )
    np.testing.assert_allclose(traj.step_height[::8], traj.p_pos[:, 2], rtol=1e-6)


def test_the_stock_forward_loop_passes(rollouts):
    c = check_of(*rollouts["stock"])
    assert c["passes"], describe(c)
    assert c["airborne_share"] < 0.005


def test_the_fast_walk_of_2026_12_18_bounces_and_todays_keeps_a_foot_down(rollouts):
    assert check_of(*rollouts["fast"])["passes"]
    c = check_of(*rollouts["old fast"])
    assert c["failed"] == ["airborne_share"], describe(c)
    assert 0.05 < c["airborne_share"] < 0.09  # 7 % at 1.7 kg over 10 s
    assert 15 < c["airborne_per_s"] < 25 and c["airborne_longest_s"] <= 0.0075 + 1e-12


def test_simulate_json_and_text_carry_the_walk_check():
    old_fast = str(ROOT / "tests" / "data" / "old_builtins" / "fast.json")
    cmd = [sys.executable, "-m", "evogait.cli", "simulate", "--gait", old_fast, "--mass", "1.7"]
    out = subprocess.run([*cmd, "--duration", "2", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    walk = json.loads(out.stdout)["walk"]
    assert walk["steps"] == 801 and walk["dt_s"] == DT and walk["passes"] is False
    text = subprocess.run([*cmd, "--duration", "2"], capture_output=True, text=True).stdout
    assert "walk check FAILS on airborne_share" in text


def test_robustness_counts_the_trials_that_pass():
    from evogait.gait import load_gait
    from evogait.robot.params import RobotParams
    from evogait.robust.robustness import robustness

    old_fast = load_gait(str(ROOT / "tests" / "data" / "old_builtins" / "fast.json"))
    r = robustness(old_fast, 3, RobotParams(mass_kg=1.7), sensitivity_steps=0)
    w = r["walk"]
    assert w["passed"] == sum(t["walk_passes"] for t in r["per_trial"]) == 0
    shares = sorted(t["airborne_share"] for t in r["per_trial"])
    assert w["airborne_share"]["median"] == pytest.approx(shares[1])
    assert w["nominal"]["walk_passes"] is False


def test_the_fitness_weighs_the_shortfall(rollouts):
    from evogait.fitness import FitnessConfig
    from evogait.gait import load_gait
    from evogait.robot import pose
    from evogait.robot.build import build_model
    from evogait.robot.params import RobotParams
    from evogait.score import score

    traj, z_fall = rollouts["old fast"]
    _, penalty = pose.fall_limits(build_model(RobotParams(mass_kg=1.7)))
    gait = load_gait(str(ROOT / "tests" / "data" / "old_builtins" / "fast.json"))
    off = score(traj, gait, z_fall, penalty, FitnessConfig(distance="speed"))
    on = score(traj, gait, z_fall, penalty, FitnessConfig(distance="speed", walk=0.02))
    assert "walk" not in off  # a weight of 0 leaves the score's keys as they were
    shortfall = on["walk"]["shortfall"]
    assert shortfall == pytest.approx((on["walk"]["airborne_share"] - 0.02) / 0.02)
    assert on["fitness"] == pytest.approx(off["fitness"] - 0.02 * shortfall, abs=1e-12)


def test_the_walk_weight_is_refused_on_warp():
    from evogait.evolve.config import ConfigError, parse_config

    base = {"name": "w", "fitness": {"walk": 0.1}, "stages": [{"mass_kg": 1.7, "generations": 1}]}
    assert parse_config(base).fitness.walk == 0.1
    with pytest.raises(ConfigError, match="walk check"):
        parse_config({**base, "evaluation": {"backend": "warp"}})
