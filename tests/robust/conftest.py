"""Shared ranges of the robustness tests."""

from __future__ import annotations

import pytest

from evogait.robust import RandomiseConfig


@pytest.fixture
def zero_ranges() -> RandomiseConfig:
    """Zero-width ranges at the default robot's own values: every variant is the robot."""
    return RandomiseConfig(
        mass_scale=(1.0, 1.0),
        floor_friction=(0.8, 0.8),
        stall_torque_scale=(1.0, 1.0),
        compliance_slope=(32,),
        armature_scale=(1.0, 1.0),
        gear_friction_scale=(1.0, 1.0),
        supply_voltage_v=(11.1, 11.1),
        stiffness_scale=(1.0, 1.0),
        latency_s=(0.0174, 0.0174),
        torso_com_x_m=(0.0, 0.0),
        torso_com_y_m=(0.0, 0.0),
        floor_pitch_rad=(0.0, 0.0),
        floor_roll_rad=(0.0, 0.0),
        init_pose_noise_rad=(0.0, 0.0),
        goal_noise_rad=(0.0, 0.0),
    )
