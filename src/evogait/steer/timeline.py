"""Timelines: gaits played one after another, joined by generated transitions.

A ``Timeline`` is what the simulator and the hardware paths play when a robot is driven:
a sequence of segments, each a function of its own time, laid end to end. It satisfies
the simulator's ``GaitLike`` (``period_s``, ``joint_targets``), so ``evogait simulate``
plays it as it plays a gait; its ``period_s`` is its whole length (the controller's
24 ms step is then whatever divides it, ``sim.servo.control_period``).

Three kinds of segment, every one continuous with the next:

- ``Hold``: one pose held (the ready pose at the start and end).
- ``Ramp``: from one pose to another along a cosine profile (zero speed at both ends),
  slow enough that no joint's target moves faster than ``speed_rad_s``; its length is
  ``pi / 2 * max |b - a| / speed_rad_s`` and at least ``MIN_RAMP_S``.
- ``Loop``: a gait's cycle from phase 0, its motion faded in and out about the gait's
  mean pose: ``mean + alpha(t) * (gait(t) - mean)`` with ``alpha`` a smoothstep from 0
  to 1 over ``fade_in_s`` and back over ``fade_out_s``. So a gait starts and ends in
  its mean pose, where both feet stand (every gait of a set is entered and left there),
  and the ramps between mean poses and the ready pose are static moves.

Switching from gait A to gait B is then: A fades out to its mean pose, a ramp to B's
mean pose (``direct``) or to the ready pose and on to B's (``via ready``), B fades in.
The fades take whole cycles (``FADE_CYCLES``) so a turn or a stride is not cut short.

The arithmetic is in radians, all of the robot's servos (``Gait.joint_targets``); the
hardware paths sample a timeline at their step and round to ticks as they do a gait.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from evogait import units
from evogait.gait.base import Gait
from evogait.robot import default_robot
from evogait.robot.spec import RobotSpec

MIN_RAMP_S = 0.3
"""Shortest ramp in s: even a small move takes a few 24 ms steps."""
FADE_CYCLES = 1
"""Whole gait cycles over which a loop's motion fades in, and again out."""
SPEED_MARGIN = 0.9
"""Ramps plan for this fraction of the speed cap, so rounding to ticks stays under it."""
MEAN_SAMPLES = 256
"""Phase samples over which a gait's mean pose is averaged."""
SETTLE_S = 0.5
"""Hold at the ready pose before the first segment and after the last."""


def speed_cap_rad_s(speed_cap: int) -> float:
    """AX-12 moving-speed units (0.111 rpm each) in rad/s (400, the default cap -> 4.65 rad/s)."""
    return float(speed_cap) * 0.111 * 2.0 * math.pi / 60.0


def ready_pose(robot: RobotSpec | None = None) -> np.ndarray:
    """(num_servos,) rad: the Robotis walk-ready pose (motion page 31) of ``robot``."""
    spec = robot or default_robot()
    ticks = np.asarray(spec.ready_pose_ticks, dtype=float)
    return units.ticks_to_rad(ticks, np.asarray(spec.servo_ids), robot=spec)


def mean_pose(gait: Gait) -> np.ndarray:
    """(num_servos,) rad: a gait's targets averaged over one cycle."""
    t = np.arange(MEAN_SAMPLES) * (gait.period_s / MEAN_SAMPLES)
    return gait.joint_targets(t).mean(axis=0)


def smoothstep(x: np.ndarray) -> np.ndarray:
    """3x^2 - 2x^3 on [0, 1] (clipped outside): 0 -> 1 with zero slope at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def ramp_duration(a: np.ndarray, b: np.ndarray, speed_rad_s: float) -> float:
    """Length in s of a cosine ramp from pose a to pose b whose fastest target moves at
    ``SPEED_MARGIN * speed_rad_s`` (a cosine's peak speed is pi / 2 times its mean)."""
    if not speed_rad_s > 0:
        raise ValueError(f"speed_rad_s must be positive, got {speed_rad_s}")
    travel = float(np.max(np.abs(np.asarray(b, float) - np.asarray(a, float))))
    return max(MIN_RAMP_S, 0.5 * math.pi * travel / (SPEED_MARGIN * speed_rad_s))


@dataclass(frozen=True, eq=False)
class Hold:
    """One pose held for ``duration_s``."""

    pose: np.ndarray
    duration_s: float
    label: str = "hold"

    def targets(self, tau: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.pose, (len(tau), len(self.pose))).copy()

    @property
    def start_pose(self) -> np.ndarray:
        return self.pose

    @property
    def end_pose(self) -> np.ndarray:
        return self.pose


@dataclass(frozen=True, eq=False)
class Ramp:
    """From pose a to pose b over ``duration_s`` along a cosine profile."""

    a: np.ndarray
    b: np.ndarray
    duration_s: float
    label: str = "ramp"

    def targets(self, tau: np.ndarray) -> np.ndarray:
        w = 0.5 - 0.5 * np.cos(math.pi * np.clip(tau / self.duration_s, 0.0, 1.0))
        return self.a[None, :] + w[:, None] * (self.b - self.a)[None, :]

    @property
    def start_pose(self) -> np.ndarray:
        return self.a

    @property
    def end_pose(self) -> np.ndarray:
        return self.b


@dataclass(frozen=True, eq=False)
class Loop:
    """A gait played from phase 0 for ``num_cycles`` cycles, faded in and out about its
    mean pose over ``fade_in_s`` and ``fade_out_s`` (0: not faded at that end)."""

    gait: Gait
    num_cycles: int
    fade_in_s: float
    fade_out_s: float
    mean: np.ndarray
    label: str = "loop"

    @property
    def duration_s(self) -> float:
        return self.num_cycles * float(self.gait.period_s)

    def alpha(self, tau: np.ndarray) -> np.ndarray:
        a = np.ones_like(tau, dtype=float)
        if self.fade_in_s > 0:
            a = a * smoothstep(tau / self.fade_in_s)
        if self.fade_out_s > 0:
            a = a * smoothstep((self.duration_s - tau) / self.fade_out_s)
        return a

    def targets(self, tau: np.ndarray) -> np.ndarray:
        g = self.gait.joint_targets(tau)
        return self.mean[None, :] + self.alpha(tau)[:, None] * (g - self.mean[None, :])

    @property
    def start_pose(self) -> np.ndarray:
        return self.targets(np.zeros(1))[0]

    @property
    def end_pose(self) -> np.ndarray:
        return self.targets(np.array([self.duration_s]))[0]


Segment = Hold | Ramp | Loop


class Timeline:
    """Segments end to end; ``joint_targets(t)`` in rad like a gait's, ``period_s`` its
    whole length. Built with ``hold``, ``ramp_to`` and ``loop``; segments may be added
    while a simulation plays it (the driving controller does), as long as each is added
    before the simulator asks for its times (``covered_s``)."""

    def __init__(
        self,
        start_pose: np.ndarray,
        speed_rad_s: float,
        robot: RobotSpec | None = None,
        horizon_s: float | None = None,
    ):
        """Args:
        start_pose: (num_servos,) rad where it starts (``ready_pose``).
        speed_rad_s: fastest target speed of the ramps (``speed_cap_rad_s``).
        robot: the robot (None: the default Type A).
        horizon_s: a fixed ``period_s`` for a timeline that grows while it plays (the
          simulator fixes its control step from ``period_s`` when it starts); None: its
          length.
        """
        self.spec = robot or default_robot()
        self.horizon_s = None if horizon_s is None else float(horizon_s)
        self.speed_rad_s = float(speed_rad_s)
        self.segments: list[Segment] = []
        self.starts: list[float] = []
        self._start_pose = np.asarray(start_pose, dtype=float).copy()
        self.compliance = None
        self.robot = None  # GaitLike: the simulator's robot check is by the gaits' robots

    # ---------------------------------------------------------------- building
    @property
    def covered_s(self) -> float:
        """End time of the last segment (0 when empty)."""
        if not self.segments:
            return 0.0
        return self.starts[-1] + self.segments[-1].duration_s

    @property
    def period_s(self) -> float:
        """Whole length in s (GaitLike; ``horizon_s`` when set); at least 1 ms."""
        if self.horizon_s is not None:
            return self.horizon_s
        return max(self.covered_s, 1e-3)

    @property
    def end_pose(self) -> np.ndarray:
        return self.segments[-1].end_pose if self.segments else self._start_pose

    def _add(self, seg: Segment) -> Segment:
        self.starts.append(self.covered_s)
        self.segments.append(seg)
        return seg

    def hold(self, duration_s: float, label: str = "hold") -> Hold:
        """Hold the current end pose for ``duration_s``."""
        return self._add(Hold(self.end_pose.copy(), float(duration_s), label))

    def ramp_to(self, pose: np.ndarray, label: str = "ramp") -> Ramp | None:
        """Move from the end pose to ``pose`` within the speed; None if already there."""
        a, b = self.end_pose.copy(), np.asarray(pose, dtype=float).copy()
        if np.max(np.abs(b - a)) < 1e-9:
            return None
        return self._add(Ramp(a, b, ramp_duration(a, b, self.speed_rad_s), label))

    def loop(
        self,
        gait: Gait,
        num_cycles: int,
        *,
        fade_in: bool = True,
        fade_out: bool = True,
        label: str = "loop",
    ) -> Loop:
        """Play ``gait`` for ``num_cycles`` cycles from the end pose, which must be its
        mean pose when faded in (``enter`` ramps there first)."""
        num_cycles = int(num_cycles)
        if num_cycles < 1:
            raise ValueError(f"num_cycles must be >= 1, got {num_cycles}")
        if fade_in and fade_out and num_cycles < 2 * FADE_CYCLES:
            raise ValueError(f"a faded loop needs at least {2 * FADE_CYCLES} cycles")
        period = float(gait.period_s)
        seg = Loop(
            gait,
            num_cycles,
            FADE_CYCLES * period if fade_in else 0.0,
            FADE_CYCLES * period if fade_out else 0.0,
            mean_pose(gait),
            label,
        )
        if np.max(np.abs(seg.start_pose - self.end_pose)) > 1e-6:
            raise ValueError(f"{label}: the loop does not start where the timeline ends")
        if self.compliance is None and getattr(gait, "compliance", None):
            # The simulator plays one compliance slope per servo for a whole rollout: the
            # first gait's that sets any (the stock pages all use the same levels).
            self.compliance = dict(gait.compliance)
        return self._add(seg)

    def play(
        self, gait: Gait, num_cycles: int, *, via_ready: bool = False, label: str = ""
    ) -> Loop:
        """Switch to ``gait`` (fade the current loop out is the caller's; here: ramp to its
        mean pose, through the ready pose if ``via_ready``) and play it faded in and out."""
        label = label or "gait"
        if via_ready:
            self.ramp_to(ready_pose(self.spec), label="to ready")
        self.ramp_to(mean_pose(gait), label=f"to {label}")
        return self.loop(gait, num_cycles, label=label)

    # ---------------------------------------------------------------- playing
    def segment_at(self, t: float) -> int:
        """Index of the segment playing at time t (the last one past the end)."""
        if not self.segments:
            raise ValueError("the timeline is empty")
        return max(0, int(np.searchsorted(np.asarray(self.starts), t, side="right")) - 1)

    def joint_targets(self, time_s: Sequence[float] | np.ndarray | float) -> np.ndarray:
        """(n, num_servos) targets in rad at times ``time_s`` (s from the start); before 0
        the first pose, past the end the last."""
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        out = np.empty((len(t), self.spec.num_servos))
        if not self.segments:
            out[:] = self._start_pose
            return out
        starts = np.asarray(self.starts)
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        for k in np.unique(index):
            rows = index == k
            seg = self.segments[k]
            tau = np.clip(t[rows] - starts[k], 0.0, seg.duration_s)
            out[rows] = seg.targets(tau)
        return out

    def labels(self) -> list[tuple[float, float, str]]:
        """(start s, end s, label) of every segment."""
        return [
            (s, s + g.duration_s, g.label) for s, g in zip(self.starts, self.segments, strict=True)
        ]

    def peak_speed_rad_s(self, kinds: tuple[type, ...] = (Ramp,), step_s: float = 0.008) -> float:
        """Fastest target speed (rad/s, finite differences at ``step_s``) within the
        segments of ``kinds`` (default: the ramps, the moves this module makes)."""
        peak = 0.0
        for seg in self.segments:
            if not isinstance(seg, kinds):
                continue
            n = max(2, int(math.ceil(seg.duration_s / step_s)) + 1)
            tau = np.linspace(0.0, seg.duration_s, n)
            v = np.abs(np.diff(seg.targets(tau), axis=0)) / (tau[1] - tau[0])
            peak = max(peak, float(v.max()))
        return peak


def fade_speed_excess(gait: Gait, step_s: float = 0.004) -> float:
    """How much faster (rad/s) the fastest target of a faded loop moves than the gait's
    own fastest target: the cost of fading, checked by the tests (<= 0 means none)."""
    tl = Timeline(mean_pose(gait), 1.0)
    seg = tl.loop(gait, 2 * FADE_CYCLES)
    n = int(math.ceil(seg.duration_s / step_s)) + 1
    tau = np.linspace(0.0, seg.duration_s, n)
    faded = np.abs(np.diff(seg.targets(tau), axis=0)).max() / (tau[1] - tau[0])
    own = np.abs(np.diff(gait.joint_targets(tau), axis=0)).max() / (tau[1] - tau[0])
    return float(faded - own)
