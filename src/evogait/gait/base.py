"""Gait: the base of every representation, a periodic map from phase to servo targets.

A gait drives ``motor_ids`` (by default its robot's ``gait_ids``: the Type A's leg
servos 9-18) through one cycle as the normalised phase s runs over [0, 1); every other
servo is held at a fixed value (``hold``) or, if not held, at the robot's ready pose
(Type A: the Robotis walk-ready pose). A gait names its robot (``robot``, default
``bioloid-a``); IDs are checked against that robot's servos. A gait may carry an AX-12
compliance slope per servo ID (``compliance``, fact sheet section 5; unnamed IDs keep
the simulator's default). Each representation
(matrix, polynomial, sinusoid, Fourier; thesis section 3.4) can be sampled to a motors x
timestamps matrix (thesis eq. 3.3) and fitted from one by least squares, so every gait
converts to every other form.
"""

from __future__ import annotations

import dataclasses
import json
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Mapping, Sequence, Sized
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar, Self

import numpy as np

from evogait.checks import as_int, as_number, as_servo_id, short_repr
from evogait.robot import DEFAULT_ROBOT, get_robot
from evogait.robot.spec import RobotSpec
from evogait.units import UNITS, ticks_to_rad, to_rad

if TYPE_CHECKING:
    from evogait.gait.matrix import MatrixGait

# Domain bounds of every gait, checked on construction (so also on load and on save).
MIN_PERIOD_S = 0.008
"""One 8 ms tick of the Robotis motion engine: the shortest step a .mtn page holds."""
MAX_PERIOD_S = 600.0
"""Ten minutes per cycle; the slowest gait in use (the original on the CM-530) is 11.8 s."""
MAX_TIMESTAMPS = 10_000
"""Columns of a matrix gait: 250x the thesis' 40; 18 x 10,000 floats are ~3 MB of JSON."""
MAX_HARMONICS = (MAX_TIMESTAMPS - 1) // 2
"""Fourier harmonics, and sinusoid oscillations per cycle: the most MAX_TIMESTAMPS resolve."""
COMPLIANCE_SLOPES = (2, 4, 8, 16, 32, 64, 128)
"""The AX-12's seven compliance-slope steps in ticks (fact sheet section 5); RoboPlus
level L (1..7) is slope 2**L, 5 -> 32 being the servo's default."""


@dataclass(frozen=True, kw_only=True, eq=False)
class Gait(ABC):
    """Periodic joint-target generator, immutable (arrays are stored read-only).

    Subclasses add their parameters as dataclass fields, set the registry key ``name``
    and ``param_keys``, and implement ``_values``, ``_fields_from_params``,
    ``to_params`` and ``from_matrix``. Equal gaits compare equal and hash alike.

    Example:
      >>> import numpy as np
      >>> from evogait.gait import FourierGait, MatrixGait, SinusoidGait
      >>> gait = SinusoidGait(
      ...     a=[20.0, 10.0], b=[1, 2], c=[0.0, 0.5], d=[512.0, 500.0],
      ...     motor_ids=(13, 14), units="ax12", period_s=2.0, hold={1: 333.5},
      ... )
      >>> gait.values([0.25]).round(3).tolist()  # (num_motors, num_phases), ticks
      [[532.0], [495.206]]
      >>> matrix = gait.to_matrix(16)  # thesis eq. 3.3: motors x timestamps
      >>> matrix.table.shape
      (2, 16)
      >>> fourier = FourierGait.from_matrix(matrix, num_harmonics=3)
      >>> bool(np.allclose(fourier.values([0.3]), gait.values([0.3])))
      True
      >>> gait.joint_targets(np.array([0.0, 0.5])).shape  # (num_times, 18), rad
      (2, 18)
      >>> gait.with_period(1.0).period_s
      1.0
    """

    # Registry key of the representation ("matrix", "polynomial", ...).
    name: ClassVar[str] = ""
    # Keys of the representation's ``to_params`` dict, all required by from_params.
    param_keys: ClassVar[tuple[str, ...]] = ()

    motor_ids: tuple[int, ...] | None = None
    """Servo IDs driven by the gait, unique, each one of the robot's; row order of values.
    None = the robot's ``gait_ids`` (Type A: 9..18)."""
    units: str = "ax12"
    """Units of the representation's values and of ``hold``: "ax12", "rad" or "deg"."""
    period_s: float = 1.0
    """Duration of one gait cycle in seconds (> 0)."""
    hold: Mapping[int, float] = field(default_factory=dict)
    """Fixed value (in ``units``) per non-driven ID; others sit at the ready pose."""
    robot: str = DEFAULT_ROBOT
    """Name of the robot (``evogait.robot.ROBOTS``) whose servo IDs the gait uses."""
    compliance: Mapping[int, int] | None = None
    """AX-12 compliance slope in ticks (one of ``COMPLIANCE_SLOPES``) per servo ID of the
    robot, driven, held or at the ready pose; IDs not named, or None for all, keep the
    simulator's default. An empty mapping is stored as None."""

    def __post_init__(self) -> None:
        spec = get_robot(self.robot)  # one line naming the choices if unknown
        if self.motor_ids is None:
            object.__setattr__(self, "motor_ids", spec.gait_ids)
        # Sizes first, so a huge input is refused before any per-item work.
        if not isinstance(self.motor_ids, Sized) or not isinstance(self.hold, Mapping):
            raise ValueError("motor_ids must be a sequence of IDs and hold a mapping")
        num_named = len(self.motor_ids) + len(self.hold)
        if num_named > spec.num_servos:
            raise ValueError(
                f"motor_ids and hold name {num_named} servos; the robot has {spec.num_servos} "
                f"(IDs {spec.id_text}, each at most once)"
            )
        ids = tuple(as_servo_id(i, "motor_ids", spec) for i in self.motor_ids)
        if not ids:
            raise ValueError("motor_ids is empty; a gait must drive at least one motor")
        if len(set(ids)) != len(ids):
            dupes = sorted(i for i, n in Counter(ids).items() if n > 1)
            raise ValueError(f"motor_ids are not unique (repeated: {dupes})")
        if not isinstance(self.units, str) or self.units not in UNITS:
            units = short_repr(self.units)
            raise ValueError(f"unknown units {units}; expected one of {', '.join(UNITS)}")
        period_s = as_number(self.period_s, "period_s")
        if not period_s > 0:
            raise ValueError(f"period_s must be positive, got {period_s}")
        if not MIN_PERIOD_S <= period_s <= MAX_PERIOD_S:
            raise ValueError(
                f"period_s {period_s:.6g} s is outside {MIN_PERIOD_S}..{MAX_PERIOD_S:g} s "
                "(one 8 ms motion-engine tick to ten minutes per cycle)"
            )
        hold: dict[int, float] = {}
        for key, value in dict(self.hold).items():
            motor_id = as_servo_id(key, "hold", spec)
            if motor_id in ids:
                raise ValueError(
                    f"hold ID {motor_id} is also in motor_ids; a motor is either driven or held"
                )
            hold[motor_id] = as_number(value, f"hold[{motor_id}]")
        object.__setattr__(self, "motor_ids", ids)
        object.__setattr__(self, "period_s", period_s)
        object.__setattr__(self, "hold", MappingProxyType(dict(sorted(hold.items()))))
        object.__setattr__(self, "compliance", _as_compliance(self.compliance, spec))

    # ------------------------------------------------------------------ evaluation
    @property
    def spec(self) -> RobotSpec:
        """The spec of the gait's robot."""
        return get_robot(self.robot)

    @property
    def num_motors(self) -> int:
        """Number of driven motors (rows of ``values``)."""
        return len(self.motor_ids)

    def values(self, phase: Sequence[float] | np.ndarray | float) -> np.ndarray:
        """Targets of the driven motors at the given cycle phases.

        Args:
          phase: (num_phases,) normalised cycle phase; wrapped mod 1 into [0, 1).

        Returns:
          (num_motors, num_phases) values in ``self.units``, rows in motor_ids order.
        """
        s = np.atleast_1d(np.asarray(phase, dtype=float))
        if s.ndim != 1:
            raise ValueError(f"phase must be 1-D, got shape {s.shape}")
        s = np.mod(s, 1.0)
        s[s >= 1.0] = 0.0  # np.mod(-1e-20, 1) rounds to 1.0
        return self._values(s)

    @abstractmethod
    def _values(self, s: np.ndarray) -> np.ndarray:
        """values() for phases already wrapped into [0, 1); (num_motors, len(s))."""

    @abstractmethod
    def to_matrix(self, num_timestamps: int) -> MatrixGait:
        """Sample the gait at phases j / num_timestamps, j = 0..num_timestamps-1.

        ``matrix.sample`` does it for every representation (``FunctionGait`` and
        ``MatrixGait``), so this module needs no matrix at run time.

        Args:
          num_timestamps: number of columns T (>= 1).

        Returns:
          MatrixGait with table (num_motors, T), same ids, units, period and hold.
        """

    @classmethod
    @abstractmethod
    def from_matrix(cls, matrix: MatrixGait) -> Self:
        """Least-squares fit of this representation to a sampled gait.

        Subclasses add keyword-only fit options (see each representation).

        Args:
          matrix: samples, table (num_motors, T) at phases j / T.

        Returns:
          A gait of this class with the matrix's ids, units, period and hold.
        """

    @classmethod
    def from_gait(cls, gait: Gait, num_timestamps: int = 256, **options: Any) -> Self:
        """Convert any gait to this representation via a sampled matrix.

        Args:
          gait: source gait.
          num_timestamps: samples per cycle used for the fit.
          **options: fit options of ``cls.from_matrix``.

        Returns:
          A gait of this class approximating ``gait``.
        """
        return cls.from_matrix(gait.to_matrix(num_timestamps), **options)

    def joint_targets(self, time_s: Sequence[float] | np.ndarray | float) -> np.ndarray:
        """Joint targets of all the robot's servos at the given times.

        Driven motors follow ``values`` at phase (t / period_s) mod 1; held IDs take
        their ``hold`` value and all others the robot's ready pose.

        Args:
          time_s: (num_times,) times in s since the start of the gait.

        Returns:
          (num_times, num_servos) joint angles in rad, columns in the robot's servo
          order (Type A: Robotis ID order, ID 1 first; 18 columns).
        """
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        if t.ndim != 1:
            raise ValueError(f"time_s must be 1-D, got shape {t.shape}")
        spec = self.spec
        targets = np.tile(self.static_targets(), (len(t), 1))
        ids = np.asarray(self.motor_ids)
        driven = self.values(t / self.period_s).T  # (num_times, num_motors)
        targets[:, spec.index(ids)] = to_rad(driven, self.units, ids, robot=spec)
        return targets

    def static_targets(self) -> np.ndarray:
        """Targets of the non-driven servos: hold values, else the robot's ready pose.

        Returns:
          (num_servos,) joint angles in rad in servo order; driven IDs hold their ready
          pose.
        """
        spec = self.spec
        targets = ticks_to_rad(np.asarray(spec.ready_pose_ticks, dtype=float), robot=spec)
        if self.hold:
            held = np.asarray(list(self.hold), dtype=int)
            values = np.asarray(list(self.hold.values()), dtype=float)
            targets[spec.index(held)] = to_rad(values, self.units, held, robot=spec)
        return targets

    # --------------------------------------------------------------- parameters
    @abstractmethod
    def to_params(self) -> dict[str, Any]:
        """Representation parameters as a JSON-ready dict (lists of floats).

        Returns:
          dict with exactly the keys ``param_keys``; from_params inverts it exactly.
        """

    @classmethod
    @abstractmethod
    def _fields_from_params(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        """Dataclass fields of the representation from a validated-keys params dict."""

    @classmethod
    def from_params(
        cls,
        params: Mapping[str, Any],
        motor_ids: Sequence[int] | None = None,
        units: str = "ax12",
        period_s: float = 1.0,
        hold: Mapping[int, float] | None = None,
        robot: str = DEFAULT_ROBOT,
        compliance: Mapping[int, int] | None = None,
    ) -> Self:
        """Build a gait from ``to_params`` output plus the common fields.

        Args:
          params: representation parameters, exactly the keys ``param_keys``.
          motor_ids: driven servo IDs, one parameter row each; None = the robot's
            ``gait_ids``.
          units: "ax12", "rad" or "deg".
          period_s: seconds per cycle.
          hold: fixed value per non-driven ID, in ``units``.
          robot: name of the gait's robot.
          compliance: AX-12 compliance slope per servo ID; None = simulator default.

        Returns:
          The gait. Raises ValueError naming the offending key on bad input.
        """
        if not isinstance(params, Mapping):
            raise ValueError(f"params must be an object, got {type(params).__name__}")
        missing = [k for k in cls.param_keys if k not in params]
        extra = sorted(str(k) for k in params if k not in cls.param_keys)
        if missing:
            raise ValueError(f"params is missing key(s) {missing} for {cls.name}")
        if extra:
            raise ValueError(f"params has unknown key(s) {extra} for {cls.name}")
        return cls(
            **cls._fields_from_params(params),
            motor_ids=None if motor_ids is None else tuple(motor_ids),
            units=units,
            period_s=period_s,
            hold=dict(hold or {}),
            robot=robot,
            compliance=None if compliance is None else dict(compliance),
        )

    def with_period(self, period_s: float) -> Self:
        """Copy of the gait with another cycle duration in seconds."""
        return dataclasses.replace(self, period_s=period_s)

    def _common(self) -> dict[str, Any]:
        """The base fields as keyword arguments for another representation."""
        return {
            "motor_ids": self.motor_ids,
            "units": self.units,
            "period_s": self.period_s,
            "hold": dict(self.hold),
            "robot": self.robot,
            "compliance": None if self.compliance is None else dict(self.compliance),
        }

    # ----------------------------------------------------- identity and pickling
    def _key(self) -> tuple[Any, ...]:
        params = json.dumps(self.to_params(), sort_keys=True)
        return (
            type(self),
            self.motor_ids,
            self.units,
            self.period_s,
            tuple(self.hold.items()),
            params,
            self.robot,
            None if self.compliance is None else tuple(self.compliance.items()),
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gait):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __reduce__(self) -> tuple[Any, ...]:
        # Rebuild through __init__ so unpickled copies are validated and read-only
        # again (a MappingProxyType cannot be pickled directly).
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["hold"] = dict(self.hold)
        if self.compliance is not None:
            fields["compliance"] = dict(self.compliance)
        return (_rebuild, (type(self), fields))


def _rebuild(cls: type[Gait], fields: dict[str, Any]) -> Gait:
    return cls(**fields)


# ---------------------------------------------------------------- validation helpers


def _as_compliance(value: Any, robot: RobotSpec) -> Mapping[int, int] | None:
    """A read-only {servo ID: compliance slope} sorted by ID, or None (also for {})."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ValueError(
            f"compliance must be a mapping of servo ID to slope, got {type(value).__name__}"
        )
    if len(value) > robot.num_servos:  # before any per-item work
        raise ValueError(
            f"compliance names {len(value)} servos; the robot has {robot.num_servos} "
            f"(IDs {robot.id_text})"
        )
    slopes: dict[int, int] = {}
    for key, slope in dict(value).items():
        motor_id = as_servo_id(key, "compliance", robot)
        slope = as_int(slope, f"compliance[{motor_id}]")
        if slope not in COMPLIANCE_SLOPES:
            raise ValueError(
                f"compliance[{motor_id}] is {short_repr(slope)}, not an AX-12 compliance "
                f"slope ({', '.join(map(str, COMPLIANCE_SLOPES))} ticks)"
            )
        slopes[motor_id] = slope
    return MappingProxyType(dict(sorted(slopes.items()))) if slopes else None


def _check_nested(value: Any, ndim: int, what: str) -> None:
    """Raise unless ``value`` is an ndim-deep nest of lists/tuples of real numbers."""
    if ndim == 0:
        as_number(value, what)
        return
    if not isinstance(value, list | tuple):
        raise ValueError(f"{what} must be a list, got {type(value).__name__}")
    for index, item in enumerate(value):
        _check_nested(item, ndim - 1, f"{what}[{index}]")


def as_float_array(value: Any, ndim: int, what: str) -> np.ndarray:
    """Validate and copy numeric input into a read-only float array.

    Args:
      value: nested lists/tuples of real numbers or a numeric numpy array.
      ndim: required number of dimensions (rectangular).
      what: name used in error messages, e.g. "params.table".

    Returns:
      A new read-only float64 array of that ndim with finite entries.
    """
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise ValueError(f"{what} must be numeric, got dtype {value.dtype}")
    else:
        _check_nested(value, ndim, what)
        if ndim == 2 and len({len(row) for row in value}) > 1:
            raise ValueError(f"{what} rows have different lengths")
    array = np.array(value, dtype=float)
    if array.ndim != ndim:
        raise ValueError(f"{what} must be {ndim}-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} contains NaN or infinite values")
    array.flags.writeable = False
    return array


def check_rows(array: Sized, num_motors: int, what: str) -> None:
    """Raise unless ``array`` has one row (first axis entry) per driven motor."""
    if len(array) != num_motors:
        raise ValueError(
            f"{what} has {len(array)} rows but motor_ids has {num_motors} motors "
            "(wrong number of motors)"
        )
