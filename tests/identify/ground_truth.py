"""The ground truth of the identification tests: a robot with known, non-default parameters."""

from __future__ import annotations

from dataclasses import replace

from evogait.robot.params import RobotParams

NOMINAL = RobotParams()
TRUTH = replace(
    NOMINAL,
    servo=replace(NOMINAL.servo, stiffness_scale=0.8, damping_scale=1.6, latency_s=0.035),
    torso_com_offset_m=(0.008, -0.006, 0.0),
)
"""Softer gains (0.8), more damping (1.6), 35 ms latency, torso CoM 8 mm ahead, 6 mm right."""
