"""NSGA-II: ranks and crowding of known fronts, survival, objectives, config, real runs
that resume bit-identically and agree on every backend, and data-only checkpoints."""

from __future__ import annotations

import json
import re
import zipfile
from importlib.util import find_spec

import numpy as np
import pytest
from tiny_run import assert_same_run, final, interrupt_after_generation_1, run_on_local_ray

from evogait.evolve import objectives as obj
from evogait.evolve.checkpoint import find_latest, list_checkpoints, load_checkpoint
from evogait.evolve.config import ConfigError, migrate_config, parse_config
from evogait.evolve.nsga2 import (
    NSGA2,
    binary_tournaments,
    load_front,
    rank_and_crowding,
    survivors,
)
from evogait.evolve.runner import create_run, run_evolution
from evogait.evolve.state import CMAState, GAState, NSGAState

# 6 individuals, 1 cycle of the original gait played 4.3x faster, 3 generations.
NSGA = {
    "name": "nsga",
    "strategy": "nsga2",
    "population_size": 6,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.2},
    "stages": [{"mass_kg": 0.58, "generations": 3}],
}
BASE = np.tile(np.linspace(400.0, 600.0, 8), (3, 1))  # (M=3, T=8)
# Five points, two objectives (both minimised): a first front of three, then two.
F = np.array([[1.0, 4.0], [2.0, 2.0], [4.0, 1.0], [3.0, 3.0], [5.0, 5.0]])


def cfg_with(**kw):
    return parse_config({**NSGA, **kw})


def _metrics(dx, heading=0.0, fell=False, **extra):
    return {"dx_m": dx, "heading_change_deg": heading, "fell": fell,
            "fall_penalty_m": 0.35 if fell else 0.0, "unstable": False, **extra}  # fmt: skip


# -- numbers -----------------------------------------------------------------------------


def test_ranks_and_crowding_of_a_known_front():
    rank, crowding = rank_and_crowding(F)
    assert rank.tolist() == [0, 0, 0, 1, 2]
    # Front 0 sorted on each objective: 1, 2, 4. The middle point's neighbours span
    # the whole range on both, so (3/3 + 3/3) / 2 objectives = 1; the extremes are inf.
    assert crowding[[0, 2]].tolist() == [np.inf, np.inf]
    assert crowding[1] == pytest.approx(1.0)
    assert crowding[3] == np.inf and crowding[4] == np.inf  # fronts of one


def test_survival_keeps_whole_fronts_then_the_extremes_of_the_split_front():
    assert survivors(F, 3).tolist() == [0, 1, 2]  # exactly the first front
    assert survivors(F, 4).tolist() == [0, 1, 2, 3]
    assert survivors(F, 2).tolist() == [0, 2]  # the extremes, not the crowded middle
    # Four points on the line x + y = 4 and a dominated one: the inner two have
    # crowding (3/4 + 3/4) / 2; keeping 3 of the 4 keeps both ends and the lower index.
    line = np.array([[0.0, 4.0], [1.0, 3.0], [3.0, 1.0], [4.0, 0.0], [5.0, 5.0]])
    rank, crowding = rank_and_crowding(line)
    assert rank.tolist() == [0, 0, 0, 0, 1]
    np.testing.assert_allclose(crowding[1:3], [0.75, 0.75])
    assert survivors(line, 3).tolist() == [0, 1, 3]  # tie at 0.75: the lower index


def test_binary_tournaments_prefer_rank_then_crowding():
    rank = np.array([0, 1, 1, 2])
    crowding = np.array([0.1, np.inf, 0.5, np.inf])
    same = np.random.default_rng(0)  # the draws binary_tournaments makes
    a = same.integers(0, 4, 1000)
    b = (a + same.integers(1, 4, 1000)) % 4
    winners = binary_tournaments(np.random.default_rng(0), rank, crowding, 1000)
    assert (a != b).all()
    pairs = {tuple(sorted(p)): w for p, w in zip(zip(a, b, strict=True), winners, strict=True)}
    assert pairs[(0, 1)] == 0 and pairs[(0, 3)] == 0  # lower rank wins
    assert pairs[(1, 2)] == 1  # same rank: larger crowding
    assert pairs[(2, 3)] == 2
    assert 3 not in winners  # the worst never wins a tournament


def test_objective_values_directions_and_unusable_members():
    names = ["dx", "heading", "energy", "speed", "fall", "fitness"]
    good = {**_metrics(0.5, heading=-20.0), "energy_j": 3.0, "sim_time_s": 2.0,
            "time_to_fall_s": None}  # fmt: skip
    fallen = {**_metrics(0.2, fell=True), "energy_j": 1.0, "time_to_fall_s": 0.5,
              "sim_time_s": 2.0}  # fmt: skip
    unstable = {**good, "unstable": True}
    natural = obj.values(names, [good, fallen, unstable, None], [0.4, 0.1, 0.4, np.nan])
    np.testing.assert_allclose(natural[0], [0.5, 20.0, 3.0, 0.25, 0.0, 0.4])
    np.testing.assert_allclose(natural[1], [0.2, 0.0, 1.0, 0.4, 0.35, 0.1])  # 0.2 m / 0.5 s
    assert np.isnan(natural[2:]).all()  # unstable physics, not evaluated
    m = obj.minimised(names, natural)
    np.testing.assert_allclose(m[0], [-0.5, 20.0, 3.0, -0.25, 0.0, -0.4])
    assert (m[2:] == obj.WORST).all()
    # A logged speed (a timed run) is used as it is.
    assert obj.values(["speed"], [{**good, "speed_m_s": 0.07}], [0.0])[0, 0] == 0.07
    robust = {**good, "fall_rate": 0.25}
    assert obj.values(["survival"], [robust], [0.0])[0, 0] == 0.75


def test_falls_as_a_constraint_rank_every_fallen_gait_behind_those_standing():
    # Member 0 fell at t = 0 with 0 m, 0 deg: unbeatable on heading, so on the front
    # when falls are only objectives; as a constraint it ranks behind all that stood.
    names = ["dx", "heading"]
    metrics = [
        {**_metrics(0.0, 0.0, fell=True), "time_to_fall_s": 0.0},
        _metrics(0.2, 5.0),
        _metrics(0.1, 1.0),
        _metrics(0.05, 9.0),  # dominated by member 2
        {**_metrics(0.3, 2.0, fell=True), "time_to_fall_s": 1.5},  # fell later
        {**_metrics(0.3, 2.0, fell=True), "fall_rate": 0.5, "time_to_fall_s": 0.1},
        {**_metrics(0.9, 0.0), "unstable": True},
    ]
    fit = [0.0, 0.2, 0.1, 0.05, 0.3, 0.3, -np.inf]
    v = obj.violations(metrics, fit)
    np.testing.assert_array_equal(
        v, [[1, -0.0], [0, 0], [0, 0], [0, 0], [1, -1.5], [0.5, -0.1], [np.inf, 0]]
    )
    f = obj.minimised(names, obj.values(names, metrics, fit))
    rank, crowding = rank_and_crowding(f, v)
    # Standing: fronts 0 and 1; then half the variants fell, a late fall, an early
    # fall, and the unstable one last.
    assert rank.tolist() == [4, 0, 0, 1, 3, 2, 5]
    assert (crowding[[0, 4, 5, 6]] == 0).all()
    assert survivors(f, 3, v).tolist() == [1, 2, 3]
    free_rank, _ = rank_and_crowding(f)  # falls as objectives only
    assert free_rank[0] == 0
    strategy = _strategy(objectives=names, falls="objective")
    state = strategy.init(np.stack([BASE] * 7))
    genomes, state = strategy.ask(np.random.default_rng(0), state)
    assert strategy.tell(genomes, np.array(fit), metrics, state).rank[0] == 0


# -- the strategy ------------------------------------------------------------------------


def _strategy(**nsga2):
    return NSGA2(cfg_with(population_size=4, nsga2=nsga2).search)


def test_tell_keeps_the_better_of_parents_and_children_and_unusable_never_win():
    strategy = _strategy(objectives=["dx", "heading"])
    state = strategy.init(strategy.initial_population(np.random.default_rng(0), BASE))
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    genomes, state = strategy.ask(rng, state)
    assert rng.bit_generator.state == before and len(genomes) == 4  # gen 0: no draws
    metrics = [_metrics(d, h) for d, h in [(0.1, 5.0), (0.2, 10.0), (0.3, 1.0), (0.0, 0.0)]]
    state = strategy.tell(genomes, np.array([0.1, 0.2, 0.3, 0.0]), metrics, state)
    assert state.rank.tolist() == [1, 1, 0, 0]  # (0.3, 1) and (0, 0) are the front
    children, asked = strategy.ask(np.random.default_rng(1), state)
    assert len(children) == 4 and len(asked.population) == 8
    assert asked.pending.tolist() == [4, 5, 6, 7]
    # Two children join parent 3 (0, 0) on the front, one is unstable (its dx of 9 m
    # counts for nothing), one is dominated by everyone but parent 1.
    told = [_metrics(0.5, 0.2), _metrics(0.7, 0.3), {**_metrics(9.0), "unstable": True},
            _metrics(0.05, 7.0)]  # fmt: skip
    fit = np.array([0.5, 0.6, -np.inf, 0.05])
    new = strategy.tell(children, fit, told, asked)
    # Survivors in index order: parents 2 (rank 1) and 3, then the two children.
    np.testing.assert_array_equal(new.population[:2], state.population[2:])
    np.testing.assert_array_equal(new.population[2:], children[:2])
    assert new.rank.tolist() == [1, 0, 0, 0]
    assert not any(np.array_equal(p, children[2]) for p in new.population)
    assert new.rank.min() == 0 and np.isfinite(new.fitness).all()
    assert new.fitness[new.best_index()] == 0.6
    assert set(strategy.front(new).tolist()) == {int(i) for i in np.flatnonzero(new.rank == 0)}


@pytest.mark.parametrize("variation", ["thesis", "sbx"])
def test_generations_are_a_function_of_the_rng_alone(variation):
    strategy = _strategy(variation=variation, objectives=["dx", "heading"])
    np.random.seed(123)
    global_before = np.random.get_state()[1].copy()

    def run(strategy):
        state = strategy.init(strategy.initial_population(np.random.default_rng(0), BASE))
        asked = []
        for g in range(3):
            genomes, state = strategy.ask(np.random.default_rng([7, 0, g]), state)
            dx = -np.abs(genomes - 450.0).mean(axis=(1, 2)) / 100
            heading = np.abs(genomes - 550.0).mean(axis=(1, 2))
            m = [_metrics(float(d), float(h)) for d, h in zip(dx, heading, strict=True)]
            state = strategy.tell(genomes, dx, m, state)
            asked.append(genomes)
        return asked, state

    a, sa = run(strategy)
    back = NSGAState.from_dict(sa.as_dict())  # through the checkpoint's fields
    b, sb = run(_strategy(variation=variation, objectives=["dx", "heading"]))
    np.testing.assert_array_equal(np.random.get_state()[1], global_before)  # untouched
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert all(((x >= 0) & (x <= 1023)).all() for x in a)
    assert not np.array_equal(a[1], a[2])
    for field in ("population", "fitness", "objectives", "rank", "crowding"):
        np.testing.assert_array_equal(getattr(back, field), getattr(sb, field))


def test_state_from_dict_refuses_other_strategies_states():
    ga = GAState(np.stack([BASE] * 2), np.zeros(2), ({}, {}))
    with pytest.raises(ValueError, match="not an NSGA-II checkpoint"):
        NSGAState.from_dict(ga.as_dict())
    cma = CMAState(ga.population, ga.fitness, ga.metrics, mean=BASE, seed=3,
                   history=np.zeros((1, 2)))  # fmt: skip
    with pytest.raises(ValueError, match="not an NSGA-II checkpoint"):
        NSGAState.from_dict(cma.as_dict())
    bad = NSGAState(ga.population, ga.fitness, ga.metrics, objectives=np.zeros((3, 2)),
                    rank=np.zeros(2, int), crowding=np.zeros(2))  # fmt: skip
    with pytest.raises(ValueError, match="do not match"):
        NSGAState.from_dict(bad.as_dict())


# -- config ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "change, key",
    [
        ({"nsga2": {"objectives": ["dx"]}}, "nsga2.objectives"),
        ({"nsga2": {"objectives": ["dx", "speed", "dx"]}}, "dx given more than once"),
        ({"nsga2": {"objectives": ["dx", "beauty"]}}, "nsga2.objectives[1]"),
        ({"nsga2": {"objectives": ["dx", "survival"]}}, "'survival' needs robust evaluation"),
        ({"nsga2": {"variation": "de"}}, "nsga2.variation"),
        ({"nsga2": {"falls": "ignore"}}, "nsga2.falls"),
        ({"nsga2": {"sbx_eta": 0}}, "nsga2.sbx_eta"),
    ],
)
def test_bad_nsga2_configs_are_one_line(change, key):
    with pytest.raises(ConfigError, match=re.escape(key)) as exc:
        cfg_with(**change)
    assert "\n" not in str(exc.value)


def test_defaults_survival_with_robust_trials_and_old_configs_migrate():
    cfg = cfg_with()
    assert cfg.search.nsga2.objectives == ("dx", "heading", "energy")
    assert cfg.search.nsga2.falls == "constraint"
    assert cfg.search.nsga2.variation == "thesis"
    robust = cfg_with(nsga2={"objectives": ["dx", "survival"]}, robust={"trials": 2})
    assert robust.search.nsga2.objectives == ("dx", "survival")
    # A config.json of a run before NSGA-II gets [search.nsga2] (never read by it).
    old = cfg_with(strategy="cmaes").model_dump(mode="json")
    del old["search"]["nsga2"]
    assert migrate_config(old)["search"]["nsga2"] == cfg.search.nsga2.model_dump(mode="json")


def _problem():
    from evogait.evolve.problem import make_run_problem, start_gait

    cfg = cfg_with()
    return make_run_problem(cfg, start_gait(cfg))


# -- real runs ---------------------------------------------------------------------------


def test_a_tiny_nsga2_run_checkpoints_data_and_its_best_is_the_fittest(tmp_path):
    # NSGA-II's own survivors (the start gait kept beside them: tests/evolve/test_keep_start.py).
    run = create_run(cfg_with(keep_start=False), tmp_path / "a")
    run_evolution(run)
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["num_evals"] for r in rows] == [6, 6, 6]  # the children only after gen 0
    for path in list_checkpoints(run):
        state = load_checkpoint(path)
        extra = state["strategy_state"]
        assert state["population"].shape == (6, 10, 40)
        assert extra["objectives"].shape == (6, 3) and extra["rank"].min() == 0
        finite = state["fitness"][np.isfinite(state["fitness"])]
        assert rows[state["generation"]]["best_fitness"] == float(finite.max())
        with zipfile.ZipFile(path) as z:  # data only
            for name in z.namelist():
                np.load(z.open(name), allow_pickle=False)
    state, best, _ = final(run)
    i = int(np.argmax(state["fitness"]))
    assert best["meta"]["metrics"] == state["metrics"][i]
    front = load_front(run)
    hook = NSGA2(cfg_with().search).front_document(
        cfg_with(), _problem(), NSGAState.from_dict(state), 0, 2
    )
    assert json.loads(json.dumps(hook)) == {
        k: v for k, v in front.items() if k not in ("checkpoint", "population")
    }
    assert front["members"] and all(m["gait"]["format"] for m in front["members"])
    # The runner wrote the stage's front file, and a resume after a kill that cut it
    # writes it again from the checkpoint, the same bytes.
    written = (run / "front_stage1.json").read_bytes()
    assert json.loads(written) == json.loads(json.dumps(hook))
    (run / "front_stage1.json").unlink()
    run_evolution(run)  # finished: nothing to evolve, the missing file is written
    assert (run / "front_stage1.json").read_bytes() == written
    ranks = state["strategy_state"]["rank"]
    assert sorted(m["index"] for m in front["members"]) == np.flatnonzero(ranks == 0).tolist()
    for m in front["members"]:  # the objectives are the metrics' own numbers
        met = m["metrics"]
        assert m["objectives"] == {"dx": met["dx_m"], "heading": abs(met["heading_change_deg"]),
                                   "energy": met["energy_j"]}  # fmt: skip


def test_interrupted_and_resumed_equals_uninterrupted_on_every_backend(tmp_path):
    ref = create_run(cfg_with(workers=1), tmp_path / "ref")
    run_evolution(ref)
    run = create_run(cfg_with(), tmp_path / "run")
    interrupt_after_generation_1(run)
    run_evolution(run, execution={"backend": "processes", "workers": 2})
    assert_same_run(ref, run)
    a, b = load_checkpoint(find_latest(ref)), load_checkpoint(find_latest(run))
    for key in ("objectives", "rank", "crowding"):
        np.testing.assert_array_equal(a["strategy_state"][key], b["strategy_state"][key])
    backends = [("threads", 2), ("processes", 2)]
    if find_spec("ray") is not None:
        backends.append(("ray", 2))  # a real local Ray, started by the evaluator
    for backend, workers in backends:
        other = create_run(cfg_with(backend=backend, workers=workers), tmp_path / backend)
        if backend == "ray":
            run_on_local_ray(other)
        else:
            run_evolution(other)
        assert_same_run(ref, other)
        rows = [json.loads(x) for x in (other / "metrics.jsonl").read_text().splitlines()]
        assert {r["backend"] for r in rows} == {backend}


def test_a_robust_nsga2_run_scores_parents_and_children_on_the_same_variants(tmp_path):
    cfg = cfg_with(
        population_size=4,
        robust={"trials": 2},
        nsga2={"objectives": ["dx", "survival"]},
        stages=[{"mass_kg": 0.58, "generations": 2}],
    )
    run = create_run(cfg, tmp_path / "r")
    run_evolution(run)
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    # Generation 1 re-evaluates the 4 parents with the 4 children: 8 x 2 rollouts
    # (and each generation the start gait, search.keep_start, on its variants).
    assert [(r["num_evals"], r["evaluations"]) for r in rows] == [(5, 10), (9, 18)]
    state = load_checkpoint(find_latest(run))
    survival = state["strategy_state"]["objectives"][:, 1]
    rates = np.array([m["fall_rate"] for m in state["metrics"]])
    np.testing.assert_array_equal(survival, 1.0 - rates)
