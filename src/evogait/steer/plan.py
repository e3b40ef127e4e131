"""Drive plans: a sequence of (gait, cycles or seconds), played with transitions.

A plan file (TOML)::

    set = "builtin"          # the steering set: builtin, stock:FILE.mtn or a set .toml
    via_ready = false        # switch gaits through the ready pose (true) or directly
    [[steps]]
    gait = "forward"         # a role of the set, or any gait (built-in name or file)
    cycles = 6               # or: seconds = 5.0 (rounded to whole cycles, at least 2)
    [[steps]]
    gait = "turn-left"
    seconds = 4.0

``compile_plan`` makes the timeline: the ready pose held ``SETTLE_S``, then per step a
ramp to the gait's mean pose (through the ready pose if ``via_ready``) and its cycles
faded in and out, and at the end a ramp back to the ready pose, held ``SETTLE_S``. The
ramps keep every target within the speed cap (the calibration's default,
``DEFAULT_SPEED_CAP``, 400 units; ``speed_cap`` in the plan to change it).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from evogait.errors import InputError
from evogait.gait import BUILTIN_GAITS, Gait, GaitFileError, load_gait
from evogait.steer.gaitset import ROLES, GaitSet, load_set
from evogait.steer.timeline import (
    FADE_CYCLES,
    SETTLE_S,
    Timeline,
    ready_pose,
    speed_cap_rad_s,
)
from evogait.transfer.calibration import DEFAULT_SPEED_CAP
from evogait.userfile import load_toml

MAX_STEPS = 1000
MAX_PLAN_S = 3600.0
MAX_PLAN_BYTES = 256 * 1024


@dataclass(frozen=True)
class Step:
    """One step of a plan: a gait and how many of its cycles."""

    gait: Gait
    num_cycles: int
    label: str


@dataclass(frozen=True)
class DrivePlan:
    """Steps played in order from the ready pose and back to it."""

    steps: tuple[Step, ...]
    via_ready: bool = False
    speed_cap: int = DEFAULT_SPEED_CAP


def cycles_for(gait: Gait, seconds: float) -> int:
    """Whole cycles of ``gait`` closest to ``seconds``, at least the two a fade needs."""
    return max(2 * FADE_CYCLES, int(math.floor(seconds / float(gait.period_s) + 0.5)))


def compile_plan(plan: DrivePlan) -> Timeline:
    """The plan as a timeline (module docstring)."""
    if not plan.steps:
        raise InputError("a drive plan needs at least one step")
    spec = plan.steps[0].gait.spec
    tl = Timeline(ready_pose(spec), speed_cap_rad_s(plan.speed_cap), spec)
    tl.hold(SETTLE_S, "ready")
    for step in plan.steps:
        tl.play(step.gait, step.num_cycles, via_ready=plan.via_ready, label=step.label)
    tl.ramp_to(ready_pose(spec), label="to ready")
    tl.hold(SETTLE_S, "ready")
    return tl


def load_plan(path: str | os.PathLike[str]) -> DrivePlan:
    """Read and check a plan file; every problem is one line (InputError)."""
    p = Path(path)
    name = str(path)
    if not p.exists():
        raise InputError(f"{name}: no such plan file")
    # The one bounded reader of user files: a regular file (a FIFO would block), its
    # size, its depth, UTF-8, numbers.
    doc = load_toml(
        p, "plan file", MAX_PLAN_BYTES, InputError, syntax="not a readable TOML plan ({error})"
    )
    unknown = set(doc) - {"set", "via_ready", "speed_cap", "steps"}
    if unknown:
        raise InputError(
            f"{name}: unknown keys {sorted(unknown)} (set, via_ready, speed_cap, steps)"
        )
    set_spec = doc.get("set", "builtin")
    if not isinstance(set_spec, str):
        raise InputError(f"{name}: set must be a string")
    if set_spec not in ("builtin",) and not set_spec.startswith("stock:"):
        set_spec = str(p.parent / set_spec)
    elif set_spec.startswith("stock:"):
        mtn = Path(set_spec[len("stock:") :])
        set_spec = "stock:" + str(mtn if mtn.is_absolute() else p.parent / mtn)
    via_ready = doc.get("via_ready", False)
    if not isinstance(via_ready, bool):
        raise InputError(f"{name}: via_ready must be true or false")
    speed_cap = doc.get("speed_cap", DEFAULT_SPEED_CAP)
    if isinstance(speed_cap, bool) or not isinstance(speed_cap, int) or not 1 <= speed_cap <= 1023:
        raise InputError(f"{name}: speed_cap must be a whole number 1..1023")
    steps = doc.get("steps")
    if not isinstance(steps, list) or not steps:
        raise InputError(f"{name}: needs [[steps]] (gait = ..., cycles = N or seconds = S)")
    if len(steps) > MAX_STEPS:
        raise InputError(f"{name}: at most {MAX_STEPS} steps")
    gaitset: GaitSet | None = None
    out: list[Step] = []
    total = 0.0
    for k, raw in enumerate(steps, 1):
        where = f"{name}: step {k}"
        if not isinstance(raw, dict) or set(raw) - {"gait", "cycles", "seconds"}:
            raise InputError(f"{where}: keys are gait and cycles or seconds")
        gspec = raw.get("gait")
        if not isinstance(gspec, str):
            raise InputError(f"{where}: gait must be a role ({', '.join(ROLES)}) or a gait")
        if gspec in ROLES:
            if gaitset is None:
                gaitset = load_set(set_spec)
            gait = gaitset[gspec]
        else:
            ref = gspec if gspec in BUILTIN_GAITS else str(p.parent / gspec)
            try:
                gait = load_gait(ref)
            except GaitFileError as err:
                raise InputError(f"{where}: {err}") from None
        has_c, has_s = "cycles" in raw, "seconds" in raw
        if has_c == has_s:
            raise InputError(f"{where}: give exactly one of cycles and seconds")
        if has_c:
            c = raw["cycles"]
            if isinstance(c, bool) or not isinstance(c, int) or not 2 * FADE_CYCLES <= c <= 10_000:
                raise InputError(f"{where}: cycles must be a whole number {2 * FADE_CYCLES}..10000")
            num_cycles = c
        else:
            s = raw["seconds"]
            if isinstance(s, bool) or not isinstance(s, int | float) or not 0 < s <= MAX_PLAN_S:
                raise InputError(f"{where}: seconds must be a number in (0, {MAX_PLAN_S:g}]")
            num_cycles = cycles_for(gait, float(s))
        total += num_cycles * float(gait.period_s)
        if total > MAX_PLAN_S:
            raise InputError(f"{name}: the plan plays more than {MAX_PLAN_S:g} s")
        out.append(Step(gait, num_cycles, gspec))
    specs = {s.gait.spec.name for s in out}
    if len(specs) > 1:
        raise InputError(f"{name}: its gaits are for different robots {sorted(specs)}")
    return DrivePlan(tuple(out), via_ready, speed_cap)


def play_timeline(timeline: Timeline, params) -> dict:  # noqa: ANN001
    """Simulate a timeline on robot ``params`` (from its first pose, for its length) and
    return the rollout's metrics (``metrics.compute_metrics``: dx, dy, heading, fall...)
    with ``length_s`` and its ``segments`` (start, end, label)."""
    from dataclasses import replace

    from evogait.metrics import compute_metrics
    from evogait.robot import pose
    from evogait.robot.build import build_model
    from evogait.sim.rollout import Simulator
    from evogait.sim.scenario import Scenario

    scenario = Scenario(robot=params, duration_s=timeline.period_s)
    with Simulator() as sim:
        (traj,) = sim.run([timeline], replace(scenario))
    z_fall, penalty = pose.fall_limits(build_model(params))
    m = compute_metrics(traj, z_fall, penalty)
    m["length_s"] = timeline.period_s
    m["segments"] = [
        {"start_s": a, "end_s": b, "label": label} for a, b, label in timeline.labels()
    ]
    return m
