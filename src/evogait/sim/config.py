"""``[simulation]``: the robot and how each gait is played on it (a run's scenario).

The bounds here are shared by run configs and the ``model`` / ``simulate`` flags.
``robot`` names a robot of ``evogait.robot.ROBOTS``; the stages give its mass.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, Field

from evogait.robot import DEFAULT_ROBOT, ROBOTS
from evogait.robot.file import RobotModel
from evogait.robot.params import SERVO_MODELS, ServoParams
from evogait.section import Section

MAX_CYCLES = 1000
"""Gait cycles per evaluation: 200x the thesis' 5."""
MIN_SIM_DT = 1e-4
"""0.1 ms, 25x finer than the chosen 2.5 ms; finer only multiplies the run time."""
MAX_SIM_DT = 0.01
"""10 ms: 4 ms already ranks a population worse (benchmarks/timestep_study.py)."""
MAX_SIMULATED_S = 3600.0
"""Simulated time of one evaluation (cycles x period): an hour, 300 cycles of the original."""
RECORD_DT = 0.02
"""Trajectories are recorded every 20 ms (``Scenario.record_dt``); sim_dt divides it."""

MIN_DURATION_S = ServoParams.control_period_s
"""Shortest fixed simulated time, 24 ms: one control period of the goal chain (the
controller sends a goal every 24 ms, sim/servo.py), so the gait gets at least one goal
past its first pose; it also spans a recorded sample past the start (RECORD_DT) and at
least two physics steps at the coarsest MAX_SIM_DT."""

NumCycles = Annotated[int, Field(ge=1, le=MAX_CYCLES)]
"""Gait cycles to play."""


def check_duration_s(duration_s: float) -> float:
    """``duration_s`` if a gait can be played that long (MIN_DURATION_S..MAX_SIMULATED_S s).

    The one bound of a fixed simulated time: run configs, ``simulate --duration`` and
    ``Scenario`` use it. Raises ValueError (one line, without the value) otherwise; NaN too.
    """
    if not MIN_DURATION_S <= duration_s <= MAX_SIMULATED_S:
        raise ValueError(
            f"must be {MIN_DURATION_S:g}..{MAX_SIMULATED_S:g} s (at least one "
            f"{MIN_DURATION_S * 1000:g} ms control period of the servos)"
        )
    return float(duration_s)


DurationS = Annotated[float, AfterValidator(check_duration_s)]
"""Fixed simulated time per gait in s, checked by ``check_duration_s``."""
MovingSpeed = Annotated[int, Field(ge=0, le=1023)]
"""AX-12 moving-speed register (address 32): 0 = maximum, else 0.111 rpm per unit."""


def _divides_record_dt(sim_dt: float) -> float:
    ratio = RECORD_DT / sim_dt
    if abs(ratio - round(ratio)) > 1e-9:
        raise ValueError(f"must divide {RECORD_DT} s (the recording step)")
    return sim_dt


SimDt = Annotated[float, Field(ge=MIN_SIM_DT, le=MAX_SIM_DT), AfterValidator(_divides_record_dt)]
"""Physics step in s: MIN_SIM_DT..MAX_SIM_DT, dividing the 20 ms recording step."""
ServoModel = Literal[tuple(SERVO_MODELS)]  # type: ignore[valid-type]
"""A key of ``evogait.robot.params.SERVO_MODELS``."""
RobotName = Literal[tuple(ROBOTS)]  # type: ignore[valid-type]
"""A key of ``evogait.robot.ROBOTS``."""


class SimulationConfig(Section):
    """The simulated robot and scenario every candidate of a run is evaluated on."""

    robot: RobotName = DEFAULT_ROBOT
    """Robot model (a key of evogait.robot.ROBOTS): 'bioloid-a', the Type A."""
    num_cycles: NumCycles = 5
    """Gait cycles per evaluation (thesis: 5); unused when ``duration_s`` is set."""
    duration_s: DurationS | None = None
    """Fixed simulated time every gait plays, in s, whatever its period (e.g. 30 s: gaits
    of different periods compete per unit time; pair with ``[fitness] distance =
    'speed'``). None: ``num_cycles`` cycles of each gait's period (the thesis)."""
    moving_speed: MovingSpeed = 0
    """AX-12 moving-speed register during evaluation (0 = maximum)."""
    sim_dt: SimDt = 0.0025
    """Physics step in s; 2.5 ms keeps the fitness ranking of 1 ms (Spearman >= 0.989
    with the measured servo, >= 0.974 with the formula one; benchmarks/timestep_study.py)."""
    servo: ServoModel = "measured"
    """Servo model: 'measured' (the AX-12 from its measurements, robot/params.py) or
    'formula' (kp = stall / slope, ideal goals: the model before the measured one;
    run directories written before it read as 'formula', which is what they ran)."""
    model: RobotModel = RobotModel()
    """Identified parameters of the robot: ``servo`` and ``body`` tables of ServoParams
    and RobotParams fields to override (a robot file's, ``evolve --robot FILE.toml``;
    robot/file.py). Empty: the plain robot; absent in run directories made before it."""


__all__ = [
    "DurationS",
    "MAX_CYCLES",
    "MAX_SIMULATED_S",
    "MIN_DURATION_S",
    "MIN_SIM_DT",
    "MovingSpeed",
    "NumCycles",
    "RobotModel",
    "RobotName",
    "SimDt",
    "SimulationConfig",
    "check_duration_s",
]
