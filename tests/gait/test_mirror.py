"""A gait's mirror image: twins swap with the joint axes' signs, twice is the gait itself,
and the mirror-symmetric model plays it to the mirror image of the walk."""

from __future__ import annotations

import numpy as np
import pytest

from evogait.gait import load_gait, original_gait
from evogait.gait.mirror import mirror_sign, mirrored, twin_of
from evogait.robot import default_robot
from evogait.robot.params import RobotParams
from evogait.score import simulate_and_score
from evogait.sim.rollout import Simulator
from evogait.sim.scenario import Scenario


def test_the_type_a_twins_and_their_signs():
    spec = default_robot()
    assert [twin_of(spec, i) for i in (1, 2, 7, 8, 17, 18)] == [2, 1, 8, 7, 18, 17]
    # Type A: every pitch and roll pair turns about mirrored axes with sign -1 (the
    # oscillator's symmetric genome uses the same signs); the yaw pair too.
    assert {mirror_sign(spec, r, r + 1) for r in range(1, 18, 2)} == {-1.0}


@pytest.mark.parametrize("name", ["original", "side-right", "turn-left"])
def test_twice_mirrored_is_the_gait(name):
    gait = original_gait() if name == "original" else load_gait(name)
    once, twice = mirrored(gait), mirrored(mirrored(gait))
    a, b = gait.to_matrix(16), twice.to_matrix(16)
    np.testing.assert_allclose(b.table, a.table, atol=1e-9)
    assert twice.hold.keys() == gait.hold.keys()
    assert all(abs(twice.hold[i] - gait.hold[i]) < 1e-9 for i in gait.hold)
    # A twin's row is its partner's, reflected: here about the ready pose in ticks too,
    # since the Type A's ready pose is (nearly) mirror-symmetric.
    ids = list(once.motor_ids)
    if 13 in ids and 14 in ids:
        spec = default_robot()
        r, l_ = ids.index(13), ids.index(14)
        ready = np.array(spec.ready_pose_ticks, dtype=float)
        src = gait.to_matrix(once.table.shape[1]).table
        np.testing.assert_allclose(once.table[l_] - ready[13], -(src[r] - ready[12]), atol=1.5)


def test_the_model_plays_the_mirror_image_of_the_walk():
    gait = load_gait("side-right")
    robot = RobotParams(mass_kg=1.7)
    with Simulator(2) as sim:
        a, b = simulate_and_score(
            sim, [gait, mirrored(gait)], Scenario(robot=robot, duration_s=5.0)
        )
    ma, mb = a.metrics, b.metrics
    assert abs(ma["dy_m"]) > 0.05  # it does step sideways
    assert mb["dx_m"] == pytest.approx(ma["dx_m"], abs=1e-3)
    assert mb["dy_m"] == pytest.approx(-ma["dy_m"], abs=1e-3)
    assert mb["heading_change_deg"] == pytest.approx(-ma["heading_change_deg"], abs=0.5)
