"""The oscillator genome: per joint an offset and K harmonics (amplitude, phase), and a period.

A walk is a limit cycle of phase-locked joint oscillations. This representation searches
that cycle directly (a central pattern generator's steady state, without its transient):
each driven joint i moves about the robot's ready pose as

  delta_i(x) = offset_i + sum_{k=1..K} A_ik sin(k x + phi_ik),   x = 2 pi t / period,

in AX-12 ticks. With ``symmetric`` (the default) the left leg is the right leg's mirror
image half a cycle later, delta_left(x) = m * delta_right(x + pi), where m = +-1 maps a
rotation of the right joint onto its mirror image on the left joint (from the joint
axes: reflecting the right joint's axis in the sagittal plane and comparing it with the
left one's; -1 for every pitch and roll joint of the Type A). The left/right coupling
that a CPG's coupling terms would settle into is then built in, and the genome halves:
for the Type A's ten leg servos and K = 2, 5 pairs x (1 + 2 K) = 25 genes, plus the
period gene. Without ``symmetric`` every joint has its own offset and harmonics: a
per-joint Fourier series in amplitude-phase form (``FourierGait``'s coefficients).

Genes lie in [0, 1023] like every genome (``timebase``): offset maps linearly onto
[-max_offset, +max_offset] ticks (gene 511.5 = the ready pose), amplitude onto
[0, max_amplitude] ticks, phase onto [0, 2 pi), the period gene log-uniformly onto
``[search.period]`` (clamped to what the servos can follow). The genome is one row,
(1, num_genes); the last gene is the period when it evolves.

A genome decodes to a matrix gait of ``SAMPLES`` columns in ticks, clipped to the
servos' tick limits, so every downstream path (cycle continuity, video, CM-530 and
.mtn export, the hardware limits) treats it as it treats the thesis' gaits.

Example:
  >>> from evogait.gait import original_gait
  >>> problem = Oscillator(original_gait(), harmonics=2)
  >>> genome = problem.encode(original_gait())
  >>> genome.shape, problem.decode(genome).table.shape
  ((1, 25), (10, 64))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evogait import units
from evogait.evolve.tick_genome import SAMPLES, gait_of, with_driven
from evogait.evolve.timebase import GENE_HI, TimeBase
from evogait.gait import Gait, MatrixGait
from evogait.gait.mirror import mirror_sign

MAX_HARMONICS = 4
"""Most harmonics per joint a config may ask for."""


def joint_groups(gait: Gait, symmetric: bool) -> tuple[tuple[int, int | None, float], ...]:
    """(lead motor index, mirrored motor index or None, mirror sign) per gene group.

    With ``symmetric``, each right servo 'r_<joint>' whose 'l_<joint>' is also driven
    leads a pair; every other driven servo is a group of its own.
    """
    spec, ids = gait.spec, list(gait.motor_ids)
    names = {spec.joint_names[spec.servo_ids.index(i)]: k for k, i in enumerate(ids)}
    groups, taken = [], set()
    for k, i in enumerate(ids):
        if k in taken:
            continue
        name = spec.joint_names[spec.servo_ids.index(i)]
        partner = names.get("l_" + name[2:]) if symmetric and name.startswith("r_") else None
        if partner is None:
            groups.append((k, None, 1.0))
        else:
            groups.append((k, partner, mirror_sign(spec, i, ids[partner])))
            taken.add(partner)
        taken.add(k)
    return tuple(groups)


@dataclass(frozen=True)
class OscillatorDecoder:
    """Picklable ``decode_fn``: genome (1, N) -> the matrix gait it describes."""

    template: Gait
    harmonics: int
    symmetric: bool
    max_offset: float
    max_amplitude: float
    timebase: TimeBase | None

    def __call__(self, genome: np.ndarray) -> MatrixGait:
        genes = np.clip(np.asarray(genome, dtype=np.float64).ravel(), 0.0, GENE_HI) / GENE_HI
        t, spec = self.template, self.template.spec
        ids = np.array(t.motor_ids)
        k = np.arange(1, self.harmonics + 1)
        x = 2.0 * np.pi * np.arange(SAMPLES) / SAMPLES
        delta = np.zeros((len(ids), SAMPLES))
        width = 1 + 2 * self.harmonics
        for n, (lead, mirror, sign) in enumerate(joint_groups(t, self.symmetric)):
            g = genes[n * width : (n + 1) * width]
            offset = (2.0 * g[0] - 1.0) * self.max_offset
            amp = g[1::2] * self.max_amplitude
            phase = 2.0 * np.pi * g[2::2]
            waves = amp[:, None] * np.sin(k[:, None] * x[None] + phase[:, None])  # (K, S)
            delta[lead] = offset + waves.sum(0)
            if mirror is not None:  # half a cycle later: harmonic k changes sign (-1)^k
                delta[mirror] = sign * (offset + (((-1.0) ** k)[:, None] * waves).sum(0))
        lo, hi = spec.tick_limits_array[spec.index(ids)].T
        ready = np.array(spec.ready_pose_ticks, dtype=float)[spec.index(ids)]
        gait = gait_of(np.clip(ready[:, None] + delta, lo[:, None], hi[:, None]), t)
        if self.timebase is None:
            return gait
        return self.timebase.played(gait, self.timebase.period_of(genome.ravel()[-1]))


@dataclass(frozen=True)
class Oscillator:
    """The oscillator representation (``search.representation = "oscillator"``)."""

    template: Gait
    """Gait whose motors, held pose, compliance and (unless it evolves) period apply."""
    harmonics: int = 2
    """K harmonics per joint."""
    symmetric: bool = True
    """Left leg = mirrored right leg half a cycle later."""
    max_offset: float = 200.0
    """Largest offset from the ready pose in ticks (200: 59 degrees)."""
    max_amplitude: float = 120.0
    """Largest amplitude of one harmonic in ticks (120: 35 degrees)."""
    timebase: TimeBase | None = None
    """The period gene's range; None: the template's period, not searched."""
    drive: tuple[int, ...] = ()
    """Servo IDs driven besides the template's (``with_driven``), e.g. the hip yaw."""

    name = "oscillator"
    lo, hi = 0.0, GENE_HI

    def __post_init__(self) -> None:
        if not 1 <= self.harmonics <= MAX_HARMONICS:
            raise ValueError(f"harmonics must be 1..{MAX_HARMONICS}, got {self.harmonics}")
        if self.drive:
            spec, own = self.template.spec, tuple(self.template.motor_ids)
            unknown = [i for i in self.drive if i not in spec.servo_ids]
            if unknown:
                raise ValueError(f"drive: {unknown} are not servos of {spec.name}")
            ids = own + tuple(i for i in spec.servo_ids if i in self.drive and i not in own)
            object.__setattr__(self, "template", with_driven(self.template, ids))

    @property
    def num_groups(self) -> int:
        return len(joint_groups(self.template, self.symmetric))

    @property
    def genome_shape(self) -> tuple[int, int]:
        extra = 0 if self.timebase is None else 1
        return (1, self.num_groups * (1 + 2 * self.harmonics) + extra)

    @property
    def decode(self) -> OscillatorDecoder:
        return OscillatorDecoder(
            self.template,
            self.harmonics,
            self.symmetric,
            self.max_offset,
            self.max_amplitude,
            self.timebase,
        )

    def encode(self, gait: Gait) -> np.ndarray:
        """Least-squares genome of ``gait``: its first K harmonics about the ready pose
        (pairs: the mean of the right joint and the mirrored left one), clipped to the
        gene ranges; the period gene from its period. A gait driving fewer servos than
        the genome has them stand still (``with_driven``)."""
        gait = with_driven(gait, tuple(self.template.motor_ids))
        spec, ids = gait.spec, np.array(gait.motor_ids)
        table = gait.to_matrix(SAMPLES).table  # (M, S) in the gait's units
        rad = units.to_rad(table.T, gait.units, ids, robot=spec)
        ticks = units.rad_to_ticks(rad, ids, robot=spec).T
        ready = np.array(spec.ready_pose_ticks, dtype=float)[spec.index(ids)]
        delta = ticks - ready[:, None]
        k = np.arange(1, self.harmonics + 1)
        x = 2.0 * np.pi * np.arange(SAMPLES) / SAMPLES
        design = np.hstack([np.ones((SAMPLES, 1)), np.cos(np.outer(x, k)), np.sin(np.outer(x, k))])
        coef, *_ = np.linalg.lstsq(design, delta.T, rcond=None)  # (1 + 2K, M)
        genes = []
        for lead, mirror, sign in joint_groups(gait, self.symmetric):
            c = coef[:, lead]
            if mirror is not None:  # the left joint, shifted back half a cycle, mirrored
                flip = np.concatenate([[1.0], (-1.0) ** k, (-1.0) ** k])
                c = 0.5 * (c + sign * flip * coef[:, mirror])
            offset, a, b = c[0], c[1 : 1 + self.harmonics], c[1 + self.harmonics :]
            amp = np.hypot(a, b)
            # A harmonic of (numerically) no amplitude has no phase: 0, not rounding noise.
            still = amp < 1e-9 * max(self.max_amplitude, 1.0)
            phase = np.where(still, 0.0, np.mod(np.arctan2(a, b), 2.0 * np.pi))
            amp = np.where(still, 0.0, amp)
            group = [0.5 * (offset / self.max_offset + 1.0)]
            for A, phi in zip(amp, phase, strict=True):
                group += [A / self.max_amplitude, phi / (2.0 * np.pi)]
            genes += group
        genome = np.clip(np.array(genes) * GENE_HI, 0.0, GENE_HI)
        if self.timebase is not None:
            genome = np.append(genome, self.timebase.gene_of(gait.period_s))
        return genome[None, :]


__all__ = [
    "MAX_HARMONICS",
    "Oscillator",
    "OscillatorDecoder",
    "joint_groups",
]
