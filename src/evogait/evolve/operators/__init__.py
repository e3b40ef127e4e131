"""Pure GA operators on the thesis' motors x timestamps genome: select, cross, mutate.

One module per operator family: ``selection`` (elites, tournaments, group winners),
``crossover``, ``mutation``, ``closure`` (cycle closure and clipping), ``initial``
(initial populations) and ``offspring`` (one child: all of them in order), over the
argument checks of ``checks``. This package's namespace holds the public functions of
all of them (``ga.ThesisGA`` calls them as ``operators.<name>``). The modules import
numpy and each other only (``checks`` first, ``offspring`` last); nothing of evogait.

The genome is the matrix of thesis eq. 3.3, a float array (num_motors, num_timestamps)
whose entry m[i, j] is the position of motor i at timestamp j. It is periodic in the
timestamp axis: timestamp T-1 is followed by timestamp 0, so "the previous timestamp"
of j = 0 is T-1 and "the next" of j = T-1 is 0. The operators are unit-agnostic (the
thesis uses AX-12 ticks) and accept extra leading axes (a population (P, M, T) is
treated as P*M motors), with timestamps always on the last axis.

Every function is pure: inputs are never modified, a new array is returned, and all
randomness comes from the ``numpy.random.Generator`` passed as the first argument
``rng``. Each random operator documents its exact draw order ("Draws:"), so a test can
replay a copy of the generator and rebuild the expected result.

Fitness is a (population_size,) float array, larger is better. ``-inf`` marks a failed
evaluation and ``nan`` is treated as ``-inf``; neither ever beats a finite value. Ties
are broken deterministically by the lower population index.

References:
  Thesis section 4.1 (initialisation from mutated copies of an existing gait),
  4.3 (selection: first-iteration group winners, final tournament selection with the
  top 10 kept as elites), 4.4 (uniform crossover, main-parent range constraint,
  fig. 4.3-4.4) and 4.5 (eq. 4.5; single, group and constrained mutation, fig. 4.5-4.7;
  closing the gap between the first and last timestamp of the cycle).
"""

from __future__ import annotations

from evogait.evolve.operators.closure import clip_genome, closure_gap, cycle_closure
from evogait.evolve.operators.crossover import (
    CROSSOVERS,
    constrained_uniform_crossover,
    crossover,
    motion_range,
    uniform_crossover,
)
from evogait.evolve.operators.initial import mutated_copies, random_population
from evogait.evolve.operators.mutation import (
    DEFAULT_NEIGHBOUR_FRACTION,
    MUTATIONS,
    constrained_mutation,
    group_mutation,
    mutate,
    prob_individual_mutated,
    single_mutation,
)
from evogait.evolve.operators.offspring import make_child
from evogait.evolve.operators.selection import (
    SELECTIONS,
    elite_indices,
    group_winners,
    random_groups,
    random_pairs,
    tournament,
    tournament_pairs,
)

__all__ = [
    "CROSSOVERS",
    "DEFAULT_NEIGHBOUR_FRACTION",
    "MUTATIONS",
    "SELECTIONS",
    "clip_genome",
    "closure_gap",
    "constrained_mutation",
    "constrained_uniform_crossover",
    "crossover",
    "cycle_closure",
    "elite_indices",
    "group_mutation",
    "group_winners",
    "make_child",
    "motion_range",
    "mutate",
    "mutated_copies",
    "prob_individual_mutated",
    "random_groups",
    "random_pairs",
    "random_population",
    "single_mutation",
    "tournament",
    "tournament_pairs",
    "uniform_crossover",
]
