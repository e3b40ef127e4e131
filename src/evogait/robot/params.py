"""Named physical parameters of a simulated robot: which robot, mass, servo, floor, dt.

Every number comes from ``reference/bioloid.md`` (the fact sheet); the ones it marks as
estimates ([E]) are chosen here, and only here, with the reason next to them. A robot's
own geometry and link masses live in its folder (``robot/bioloid_a/params.py``).
Lengths in m, masses in kg, angles in rad.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import AfterValidator

from evogait.ax12 import RAD_PER_TICK
from evogait.checks import as_servo_id
from evogait.robot.bioloid_a.params import PHYSICAL_MASS_KG, PRESETS_KG
from evogait.robot.registry import get_robot

if TYPE_CHECKING:
    from evogait.robot.spec import RobotSpec

__all__ = [
    "MAX_MASS_KG",
    "MIN_MASS_KG",
    "MassKg",
    "PHYSICAL_MASS_KG",
    "PRESETS_KG",
    "REFERENCE_VOLTAGE_V",
    "STIFFNESS_BY_SLOPE_NM_PER_RAD",
    "Disturbance",
    "FORMULA_SERVO",
    "JOINT_BOUNDS",
    "RobotParams",
    "SERVO_MODELS",
    "ServoParams",
    "check_mass_kg",
    "preset",
    "with_mass",
]

# Bounds of the total mass, kg: a sixth of the lightest model in use (the V-REP 0.58 kg)
# up to ~6x the real robot, far past what 18 AX-12As (1.5 N m stall) can lift.
MIN_MASS_KG = 0.1
MAX_MASS_KG = 10.0


def check_mass_kg(mass_kg: float) -> float:
    """``mass_kg`` as a float if a robot can have it (MIN_MASS_KG..MAX_MASS_KG kg).

    The one mass check: run configs, command-line flags and ``with_mass`` use it.
    Raises ValueError (one line, without the value: callers add it) otherwise; NaN too.
    """
    if not MIN_MASS_KG <= mass_kg <= MAX_MASS_KG:
        raise ValueError(f"a robot's total mass must be {MIN_MASS_KG:g}..{MAX_MASS_KG:g} kg")
    return float(mass_kg)


MassKg = Annotated[float, AfterValidator(check_mass_kg)]
"""Total robot mass in kg, checked by ``check_mass_kg`` (a pydantic field type)."""


STIFFNESS_BY_SLOPE_NM_PER_RAD = MappingProxyType(
    {2: 129.0, 4: 74.5, 8: 51.0, 16: 17.0, 32: 17.0, 64: 9.27, 128: 4.43}
)
"""Static stiffness of an AX-12 per compliance slope (ticks), beyond the margin, N m/rad.

Slopes 8-128: Jie Tan's Bioloid GP measurement (fact sheet section 5, repo jietan/bioGP,
one hip servo) [V]; 2 and 4 were not measured: the power law fitted to the five
measurements, 223 * slope^-0.79 [E]. At the default slope 32 this is 1.9x the
stall / (slope * rad per tick) estimate (9.2 N m/rad). The bench supply of the
measurement is not given; it is taken as the 12 V rating [E]."""
REFERENCE_VOLTAGE_V = 12.0
"""Supply at which the AX-12's stall torque, no-load speed and stiffness are rated [V]."""


@dataclass(frozen=True)
class ServoParams:
    """AX-12A servo (fact sheet section 5): a DC motor behind the compliance controller.

    Output torque for a position error e = goal - q (``evogait.sim.servo`` documents how
    the MJCF actuators realise it):

        tau = 0                                             for |e| <= margin
        tau = sign(e) * min(punch + kp * (|e| - margin), stall)   beyond it
        minus the back-EMF (stall / no_load_speed) * dq

    The clip is the PWM duty saturating; the velocity term gives the linear torque-speed
    line from stall at rest to zero at no-load speed. Torques scale with the supply
    voltage; the back-EMF damping does not. The controller (the live player, the CM-530
    program) sends goals every ``control_period_s``, quantised to whole ticks; each
    reaches the servo ``latency_s`` later and the servo's goal then travels toward it at
    the moving speed (0 = no limit).

    Real servos differ from one another: the ``joint_*`` fields give single units their
    own stiffness, latency, dead band, punch and zero, as (servo ID, value) pairs like
    ``joint_slopes`` (each ID at most once, one of the robot's; IDs not named are the
    model's servo). Empty, the default, every servo is the same.
    """

    stall_torque_nm: float = 1.5
    """Stall torque at the 12 V rating [V]; a unit's own strength (randomised as a scale)."""
    no_load_speed_rad_s: float = 59.0 * 2 * np.pi / 60  # 6.18 rad/s [V]
    """No-load speed at the 12 V rating (59 rpm) [V]."""
    supply_voltage_v: float = 11.1
    """Supply: the Type A's 3-cell LiPo at its nominal 11.1 V [V]; torques and speed
    scale with it (fact sheet: <= 1.39 N m at 11.1 V) [D]."""
    compliance_slope: int = 32
    """Compliance slope in ticks (registers 28/29, default 32) [V]; a key of
    ``STIFFNESS_BY_SLOPE_NM_PER_RAD``."""
    joint_slopes: tuple[tuple[int, int], ...] = ()
    """Per servo ID, a slope that overrides ``compliance_slope`` ((id, slope) pairs,
    e.g. from a RoboPlus page's compliance levels); each ID at most once, and one of the
    robot's (``RobotParams`` checks that)."""
    stiffness_scale: float = 1.0
    """Factor on the measured stiffness (the whole-robot fit scaled gains 0.75-1.08) [V]."""
    compliance_margin: int = 1
    """Compliance margin in ticks (registers 26/27, default 1): no torque inside it [V]."""
    punch: int = 32
    """Punch register (address 48, default 32): the torque just beyond the margin, in
    1/1023 of the stall torque [V]."""
    moving_speed: int = 0
    """Moving-speed register (address 32): 0 = as fast as the motor can, else 0.111 rpm/unit."""
    control_period_s: float = 0.024
    """Time between goal updates: the rows of the live player and the CM-530 program,
    three 8 ms ticks of the motion engine (``transfer.playback.DEFAULT_STEP_MS``) [V];
    0 = a new goal every physics step."""
    latency_s: float = 0.0174
    """Delay from a goal being sent to the servo acting on it: the lowest AX-12+
    actuator latency measured (Smith & Jivraj: 17.4-50.2 ms); the CM-530 writes on the
    bus directly, so the USB latency (14-20 ms) of a PC does not add [V]/[E]."""
    quantise_goals: bool = True
    """Goals are whole ticks (the Goal Position register is an integer) [V]."""
    backlash_rad: float = 0.0
    """Gear backlash: the link's free play around the gear, in total. No AX-12 figure is
    published (all-plastic gears); Webots uses 0.01 rad for the MX-28 [E]. So 0 by
    default, and [0, 0.01] is the range to randomise. With backlash the model gets a
    second hinge per servo, on the link side of the first, limited to +-backlash/2 and
    with no inertia of its own; the servo's loop closes on the gear side (the recorded
    joint angles are the gear's, within backlash/2 of the link's)."""
    armature_kgm2: float = 0.005
    """Reflected rotor inertia [E]: a ~8e-8 kg*m^2 cored-motor rotor times the 254:1 gear
    squared (Rhoban measured 0.0011 for the XL-320, 0.0117 for the MX-64). It also keeps
    light links with saturated actuators stable (MuJoCo 4)."""
    frictionloss_nm: float = 0.02
    """Gear-train dry friction [E] (Tan's model used 0.03 N m)."""
    damping_scale: float = 1.0
    """Factor on the back-EMF damping (stall / no-load speed): what ``evogait identify``
    fits to a step response (Tan: kd/I = 83 1/s); 1 = the datasheet line."""
    joint_stiffness_scales: tuple[tuple[int, float], ...] = ()
    """Per servo ID, a factor on that unit's stiffness beyond the margin (on top of
    ``stiffness_scale``). One hip servo is all that was measured; the fact sheet treats
    kp at slope 32 as 9-18 N m/rad [V]/[E], so units may differ by up to 2x."""
    joint_latencies_s: tuple[tuple[int, float], ...] = ()
    """Per servo ID, its own goal-to-servo delay in s, overriding ``latency_s``: the
    measured AX-12+ actuator latencies spread over 17.4-50.2 ms [V]. Each servo's goals
    are then delayed by its own amount (``sim.servo.GoalSchedule``)."""
    joint_margins_ticks: tuple[tuple[int, float], ...] = ()
    """Per servo ID, its dead band in ticks, overriding ``compliance_margin``; it may be
    fractional: a unit's effective band (potentiometer, gear play at the pot) [E]."""
    joint_punch_scales: tuple[tuple[int, float], ...] = ()
    """Per servo ID, a factor on its punch torque (``punch_nm``): how hard a unit's motor
    starts from the dead band [E]; 0 = no punch."""
    joint_zero_offsets_ticks: tuple[tuple[int, float], ...] = ()
    """Per servo ID, how far its real zero lies from the model's, in ticks (assembly: the
    horn on its spline, the potentiometer's zero; calibration error) [E]: a goal of g
    ticks drives that joint to the model's angle of g + offset ticks."""

    def __post_init__(self) -> None:
        ids = [servo_id for servo_id, _ in self.joint_slopes]
        if len(set(ids)) != len(ids):  # as a gait's compliance table (gait/file.py) refuses
            twice = next(i for i in ids if ids.count(i) > 1)
            raise ValueError(f"joint_slopes names servo ID {twice} twice")
        for slope in (self.compliance_slope, *(s for _, s in self.joint_slopes)):
            if slope not in STIFFNESS_BY_SLOPE_NM_PER_RAD:
                steps = ", ".join(map(str, STIFFNESS_BY_SLOPE_NM_PER_RAD))
                raise ValueError(f"compliance slope must be one of {steps}, got {slope}")
        for name, (lo, hi) in JOINT_BOUNDS.items():
            _check_pairs(name, getattr(self, name), lo, hi)

    @property
    def voltage_factor(self) -> float:
        """Supply voltage over the 12 V rating: the factor on every torque and the speed."""
        return self.supply_voltage_v / REFERENCE_VOLTAGE_V

    @property
    def max_torque_nm(self) -> float:
        """Stall torque at the supply voltage: the most the servo delivers."""
        return self.stall_torque_nm * self.voltage_factor

    @property
    def punch_nm(self) -> float:
        """Torque just beyond the compliance margin."""
        return min(self.punch / 1023.0, 1.0) * self.max_torque_nm

    def slope_of(self, servo_id: int) -> int:
        """Compliance slope of servo ``servo_id`` (its override, else the default)."""
        return dict(self.joint_slopes).get(int(servo_id), self.compliance_slope)

    def kp_of(self, servo_id: int) -> float:
        """Stiffness beyond the margin of servo ``servo_id`` at the supply voltage, N m/rad."""
        measured = STIFFNESS_BY_SLOPE_NM_PER_RAD[self.slope_of(servo_id)]
        strength = self.stall_torque_nm / ServoParams.stall_torque_nm
        kp = measured * self.stiffness_scale * strength * self.voltage_factor
        return kp * _value_of(self.joint_stiffness_scales, servo_id, 1.0)

    def latency_of(self, servo_id: int) -> float:
        """Goal-to-servo delay of servo ``servo_id`` in s (its own, else ``latency_s``)."""
        return float(_value_of(self.joint_latencies_s, servo_id, self.latency_s))

    def margin_ticks_of(self, servo_id: int) -> float:
        """Dead band of servo ``servo_id`` in ticks (its own, else ``compliance_margin``)."""
        return _value_of(self.joint_margins_ticks, servo_id, self.compliance_margin)

    def margin_rad_of(self, servo_id: int) -> float:
        """Dead band of servo ``servo_id`` in rad."""
        return self.margin_ticks_of(servo_id) * RAD_PER_TICK

    def punch_nm_of(self, servo_id: int) -> float:
        """Torque just beyond the dead band of servo ``servo_id`` (at most the stall)."""
        scaled = self.punch_nm * _value_of(self.joint_punch_scales, servo_id, 1.0)
        return min(scaled, self.max_torque_nm)

    def zero_offset_ticks_of(self, servo_id: int) -> float:
        """Where servo ``servo_id``'s real zero lies from the model's, ticks (0: none)."""
        return float(_value_of(self.joint_zero_offsets_ticks, servo_id, 0.0))

    @property
    def per_servo(self) -> bool:
        """Whether any unit differs from the others (a ``joint_*`` table is set)."""
        return any(getattr(self, name) for name in JOINT_BOUNDS)

    @property
    def kp_nm_per_rad(self) -> float:
        """Stiffness at the default compliance slope (``kp_of`` a servo without override)."""
        return self.kp_of(-1)

    @property
    def damping_nms_per_rad(self) -> float:
        """Back-EMF damping: stall torque over no-load speed (the voltage cancels), times
        ``damping_scale``."""
        return self.stall_torque_nm / self.no_load_speed_rad_s * self.damping_scale

    @property
    def no_load_speed_at_supply_rad_s(self) -> float:
        """No-load speed at the supply voltage."""
        return self.no_load_speed_rad_s * self.voltage_factor

    @property
    def margin_rad(self) -> float:
        """Compliance margin in rad."""
        return self.compliance_margin * RAD_PER_TICK

    @property
    def speed_limit_rad_s(self) -> float:
        """Top speed of the command for the moving-speed register; inf for 0 (no limit)."""
        if self.moving_speed == 0:
            return float("inf")
        return self.moving_speed * 0.111 * 2 * np.pi / 60


JOINT_BOUNDS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "joint_stiffness_scales": (0.01, 100.0),
        "joint_latencies_s": (0.0, 0.5),
        "joint_margins_ticks": (0.0, 255.0),
        "joint_punch_scales": (0.0, 100.0),
        "joint_zero_offsets_ticks": (-255.0, 255.0),
    }
)
"""Per-servo ``ServoParams`` tables and the range their values must lie in (the bounds
of the matching whole-robot fields in robot files: scales 0.01..100, latency 0..0.5 s,
margin 0..255 ticks; a zero offset of up to a quarter turn)."""


def _value_of(pairs: tuple[tuple[int, float], ...], servo_id: int, default: float) -> float:
    """The value ``pairs`` give servo ``servo_id``, else ``default``."""
    for sid, value in pairs:
        if sid == servo_id:
            return value
    return default


def _check_pairs(name: str, pairs: object, lo: float, hi: float) -> None:
    """ValueError (one line naming ``name``) unless ``pairs`` are (servo ID, number) pairs,
    each ID once, each number finite in lo..hi."""
    if not isinstance(pairs, tuple):
        raise ValueError(f"{name} must be a tuple of (servo ID, value) pairs")
    seen: set[int] = set()
    for pair in pairs:
        if not (isinstance(pair, tuple) and len(pair) == 2):
            raise ValueError(f"{name} must hold (servo ID, value) pairs, got {pair!r:.40}")
        sid, value = pair
        if isinstance(sid, bool) or not isinstance(sid, int | np.integer):
            raise ValueError(f"{name}: servo ID must be an integer, got {sid!r:.40}")
        if sid in seen:
            raise ValueError(f"{name} names servo ID {sid} twice")
        seen.add(sid)
        ok = not isinstance(value, bool) and isinstance(value, int | float | np.number)
        if not (ok and np.isfinite(value) and lo <= value <= hi):
            raise ValueError(f"{name}: servo {sid}: must be {lo:g}..{hi:g}, got {value!r:.40}")


FORMULA_SERVO = ServoParams(
    supply_voltage_v=REFERENCE_VOLTAGE_V,
    stiffness_scale=1.5 / (32 * RAD_PER_TICK) / STIFFNESS_BY_SLOPE_NM_PER_RAD[32],
    compliance_margin=0,
    punch=0,
    control_period_s=0.0,
    latency_s=0.0,
    quantise_goals=False,
)
"""The servo model before the measured one (the formula model): kp = stall / (32 ticks),
12 V, no margin or punch, goals continuous and immediate. It reproduces those results
(benchmarks/original_gait.py --ablation; tests/regression)."""


SERVO_MODELS: Mapping[str, ServoParams] = MappingProxyType(
    {"measured": ServoParams(), "formula": FORMULA_SERVO}
)
"""Servo models by name (``[simulation] servo``): the measured AX-12 (the default) and
the formula servo the thesis reproduction was verified on (runs made before it)."""


@dataclass(frozen=True)
class Disturbance:
    """Noise a random variant meets: on the pose it starts in and on every goal sent.

    Both are drawn from ``default_rng(seed)``, so a variant is reproducible as a value.
    """

    init_pose_noise_rad: float = 0.0
    """Each joint starts up to this far (uniform) from the gait's first pose."""
    goal_noise_rad: float = 0.0
    """Standard deviation of Gaussian noise on every goal the controller sends (before
    it is quantised to ticks)."""
    seed: int = 0
    """Seed of the noise."""

    @property
    def active(self) -> bool:
        return self.init_pose_noise_rad > 0 or self.goal_noise_rad > 0


@dataclass(frozen=True)
class RobotParams:
    """Everything the MJCF builder needs. Total mass scales the whole mass distribution."""

    mass_kg: float = PHYSICAL_MASS_KG
    """Total mass; every link mass and inertia is scaled by mass_kg / the robot's
    physical mass (1.7 kg for the Type A)."""
    servo: ServoParams = field(default_factory=ServoParams)
    """Servo model shared by all joints."""
    floor_friction: float = 0.8
    """Sliding friction of sole on floor [E] (plastic sole on a wooden/lab floor)."""
    shin_length_m: float | None = None
    """Knee to ankle pitch; None = the robot's own (Type A: 71 mm, TYPEA-URDF; BKOP says
    76.4 mm) [E]."""
    foot_x_offset_m: float = 0.0
    """Sole centre ahead of the ankle axis; TYPEA-URDF centres it (DXYDAS: -16 mm) [E]."""
    sim_dt: float = 0.0025
    """Physics time step in s. With the measured servo, a population of 40 ranks at
    2.5 ms like at 1 ms (Spearman 0.989-0.994 on the light and heavy model, just under
    a 1e-4 friction change at 1 ms: 0.995-0.999); 4 ms falls to 0.902
    (benchmarks/timestep_study.py; the formula servo: 0.974-0.996 vs 0.978-0.999)."""

    torso_com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Shift of the torso's centre of mass (battery, CM-530) from its estimate, m. The
    one whole-robot identification found the CoM offset the parameter that mattered
    most (fact sheet section 5); the estimate itself is [E]."""
    floor_tilt_rad: tuple[float, float] = (0.0, 0.0)
    """Floor slope about x (roll: to the robot's left side down) and y (pitch: positive
    = downhill ahead), realised by tilting gravity."""
    disturbance: Disturbance = field(default_factory=lambda: Disturbance())
    """Noise on the initial pose and on every servo goal (none by default)."""
    name: str = "bioloid-a"
    """Robot in the ``evogait.robot.ROBOTS`` registry (``--robot``)."""
    on_stand: bool = False
    """Torso fixed in the air (no free joint; the robot hangs, feet clear of the floor):
    the step tests of ``evogait identify``. The joint angles are then the whole qpos."""

    def __post_init__(self) -> None:
        spec = self.spec  # an unknown robot name fails here, in one line
        if self.servo.joint_slopes or self.servo.per_servo:
            for name in ("joint_slopes", *JOINT_BOUNDS):
                for servo_id, _ in getattr(self.servo, name):
                    as_servo_id(servo_id, name, spec)  # as a gait's compliance IDs

    @property
    def gravity(self) -> tuple[float, float, float]:
        """Gravity in the world frame, m/s^2: straight down, tilted by ``floor_tilt_rad``."""
        roll, pitch = self.floor_tilt_rad
        g = 9.81
        # Down (0, 0, -g) rotated by the tilt: pitch > 0 pulls forward (+x), roll > 0 left (+y).
        return (
            g * np.sin(pitch) * np.cos(roll),
            g * np.sin(roll),
            -g * np.cos(pitch) * np.cos(roll),
        )

    @property
    def spec(self) -> RobotSpec:
        """The robot's spec (servo IDs, names, builder)."""
        return get_robot(self.name)

    @property
    def mass_scale(self) -> float:
        """Factor on every link mass and inertia of the robot at its physical mass."""
        return self.mass_kg / self.spec.physical_mass_kg


def preset(name: str, robot: str = "bioloid-a") -> RobotParams:
    """RobotParams of a named mass preset of a robot ("vrep" 0.58 kg, "physical")."""
    presets = RobotParams(name=robot).spec.mass_presets_kg
    if name not in presets:
        raise ValueError(f"unknown preset {name!r}; expected one of {', '.join(presets)}")
    return RobotParams(mass_kg=presets[name], name=robot)


def with_mass(params: RobotParams, mass_kg: float) -> RobotParams:
    """Copy of ``params`` with another total mass in MIN_MASS_KG..MAX_MASS_KG kg."""
    try:
        mass_kg = check_mass_kg(mass_kg)
    except ValueError as exc:
        raise ValueError(f"{exc}, got {mass_kg}") from None
    return replace(params, mass_kg=mass_kg)
