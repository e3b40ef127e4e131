"""Scenario: the robot, its servo settings and floor, and how long and how finely to simulate."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from evogait.robot import DEFAULT_ROBOT
from evogait.robot.file import Overrides
from evogait.robot.params import SERVO_MODELS, RobotParams
from evogait.sim.config import check_duration_s


@dataclass(frozen=True)
class Scenario:
    """What a simulated gait is played on, and how the run is recorded."""

    robot: RobotParams = field(default_factory=RobotParams)
    """Robot model: mass, servo model (incl. moving speed), floor friction, physics dt."""
    num_cycles: int = 5
    """Gait cycles to play (thesis 5.1: five); ignored when ``duration_s`` is set."""
    duration_s: float | None = None
    """Simulated time every gait plays in s, whatever its period (fitness per unit time);
    None: ``num_cycles`` cycles of each gait's own period (the thesis)."""
    settle_s: float = 1.0
    """Time the robot holds the gait's first pose before the gait starts (not recorded)."""
    record_dt: float = 0.02
    """Sample interval of the returned trajectory in s (a multiple of the physics dt)."""
    chunk_s: float = 1.0
    """Length of one rollout call; a candidate that has fallen stops after its chunk."""
    stop_on_fall: bool = True
    """Stop simulating a candidate once it has fallen (its metrics do not change)."""

    @classmethod
    def for_robot(
        cls,
        mass_kg: float,
        *,
        robot: str = DEFAULT_ROBOT,
        num_cycles: int = 5,
        moving_speed: int = 0,
        sim_dt: float | None = None,
        servo: str = "measured",
        model: Overrides | None = None,
        duration_s: float | None = None,
    ) -> Scenario:
        """A robot at ``mass_kg`` with every servo at ``moving_speed``.

        Args:
          mass_kg: total robot mass in kg.
          robot: robot name (a key of ``evogait.robot.ROBOTS``; default the Type A).
          num_cycles: gait cycles to play.
          moving_speed: AX-12 moving-speed register (0 = maximum).
          sim_dt: physics step in s (None: the robot's default).
          servo: servo model, a key of ``robot.params.SERVO_MODELS``.
          model: identified parameters applied to that robot and servo (a robot
            file's overrides; None: none). ``moving_speed`` is set after them.
          duration_s: fixed simulated time per gait in s (None: ``num_cycles`` cycles).
        """
        dt = {} if sim_dt is None else {"sim_dt": sim_dt}
        base = RobotParams(mass_kg=mass_kg, name=robot, servo=SERVO_MODELS[servo], **dt)
        if model is not None:
            base = model.apply(base)
        params = replace(base, servo=replace(base.servo, moving_speed=moving_speed))
        return cls(robot=params, num_cycles=num_cycles, duration_s=duration_s)

    def __post_init__(self) -> None:
        dt = self.robot.sim_dt
        if self.num_cycles < 1:
            raise ValueError(f"num_cycles must be >= 1, got {self.num_cycles}")
        if self.duration_s is not None:
            try:
                check_duration_s(self.duration_s)
            except ValueError as exc:
                raise ValueError(f"duration_s {exc}, got {self.duration_s}") from None
        if not dt > 0:
            raise ValueError(f"sim_dt must be > 0, got {dt}")
        for name in ("settle_s", "record_dt", "chunk_s"):
            value = getattr(self, name)
            if not value >= dt:
                raise ValueError(f"{name} must be at least the physics step {dt} s, got {value}")
        ratio = self.record_dt / dt
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"record_dt {self.record_dt} is not a multiple of sim_dt {dt}")
