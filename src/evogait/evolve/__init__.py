"""Search: strategies (the thesis' GA of chapter 4), problems, the runner and its config.

``evogait.evolve.operators`` holds selection, crossover, mutation and initialisation
(thesis sections 4.1 and 4.3-4.5) as pure numpy functions; ``ga.ThesisGA`` is the
first strategy (init / ask / tell over ``state.GAState``), ``cmaes.CMAES`` the second
(pycma's CMA-ES over ``state.CMAState``), ``nsga2.NSGA2`` the third (multi-objective,
over ``state.NSGAState``), ``repertoire.Repertoire`` the fourth (quality diversity,
pyribs' CMA-MAE or MAP-Elites over ``state.QDState``); ``problem`` turns genomes into
gaits for evaluation; ``runner`` is the only loop. The registries below are the single
source of the strategy and representation names (config literals derive from them).

May import: everything below it (``robot``, ``gait``, ``sim``, ``balance``, ``fitness``,
``metrics``, ``evaluate``, ``robust``, ``transfer`` for the speed cap and the playback
step, and the base: ``errors``, ``checks``, ``section``, ``registry``, ``outputs``,
``userfile``, ``atomic``); ``viz`` only inside ``tensorboard_log``'s figure function;
never ``live``, ``cli``.
"""

from __future__ import annotations

from typing import Any

from evogait.registry import resolve

STRATEGIES: dict[str, str] = {
    "thesis_ga": "evogait.evolve.ga:ThesisGA",
    "cmaes": "evogait.evolve.cmaes:CMAES",
    "nsga2": "evogait.evolve.nsga2:NSGA2",
    "repertoire": "evogait.evolve.repertoire:Repertoire",
}
"""Strategy name -> its class, "module:class": ``cls(cfg)`` with init / ask / tell,
``initial_population``, ``diversity`` and ``state_class`` (its checkpoint state)."""
REPRESENTATIONS: dict[str, str] = {
    "matrix": "evogait.evolve.problem:TickMatrix",
    "oscillator": "evogait.evolve.oscillator:Oscillator",
    "gains": "evogait.evolve.balance_genes:FixedGait",
}
"""Genome representation name -> its problem class: ``cls(template, **options)``
(``problem.make_run_problem`` passes a run's options)."""


def make_strategy(name: str, cfg: Any) -> Any:
    """The strategy registered as ``name``, built on the run's search settings."""
    return resolve(STRATEGIES, name, "strategy")(cfg)


def make_problem(name: str, template: Any, **options: Any) -> Any:
    """The problem of representation ``name`` over ``template`` (a Gait)."""
    return resolve(REPRESENTATIONS, name, "representation")(template, **options)


__all__ = ["REPRESENTATIONS", "STRATEGIES", "make_problem", "make_strategy"]
