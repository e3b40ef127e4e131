"""Tests for evogait.evolve.operators: exact values on hand-built genomes.

Random operators are checked two ways: with a ``Scripted`` generator that hands out
fixed draws (and checks the documented draw order, method by method), so expected
values are computed by hand; and by replaying a copy of a real ``default_rng``.
"""

from __future__ import annotations

import numpy as np
import pytest

from evogait.evolve import operators as ops

NEG_INF = -np.inf


class Scripted:
    """Stand-in for ``numpy.random.Generator`` that returns scripted draws in order.

    Each script entry is ``(method, value)``; a call must match the next entry's method
    and the requested size must match the value's shape.
    """

    def __init__(self, *script: tuple[str, object]) -> None:
        self.script = list(script)

    def _next(self, method: str, size: object) -> np.ndarray:
        assert self.script, f"unexpected extra draw {method}({size})"
        expected_method, value = self.script.pop(0)
        assert method == expected_method, f"draw order: got {method}, want {expected_method}"
        value = np.asarray(value)
        if size is not None:
            size = (size,) if np.isscalar(size) else tuple(size)
            assert value.shape == size, f"{method} size {size} != scripted {value.shape}"
        return value

    def random(self, size=None):
        return self._next("random", size)

    def standard_normal(self, size=None):
        return self._next("standard_normal", size)

    def done(self) -> bool:
        return not self.script


# A 2x5 main parent: row 0 moves, row 1 is a plateau.
MAIN = np.array([[0.0, 2.0, 6.0, 5.0, 5.0], [10.0, 10.0, 10.0, 10.0, 10.0]])
SECOND = np.array([[9.0, -9.0, 3.0, 7.0, 11.0], [12.0, 9.0, 11.0, 8.0, 10.0]])
# A 1x4 genome for the mutations.
G14 = np.array([[0.0, 4.0, 4.0, 10.0]])


# ------------------------------------------------------------------------ selection


def test_elite_indices_order_ties_and_failures():
    fitness = np.array([1.0, NEG_INF, 3.0, np.nan, 3.0, 2.0])
    assert ops.elite_indices(fitness, 4).tolist() == [2, 4, 5, 0]
    # -inf and nan (a failed evaluation) rank last, tie broken by lower index.
    assert ops.elite_indices(fitness, 6).tolist() == [2, 4, 5, 0, 1, 3]
    assert ops.elite_indices(fitness, 0).tolist() == []
    assert ops.elite_indices([NEG_INF, NEG_INF, -1e300], 1).tolist() == [2]
    with pytest.raises(ValueError):
        ops.elite_indices(fitness, 7)


def test_tournament_full_group_returns_global_best_lowest_index():
    # Drawing every individual (only possible if the draws are distinct) must find
    # the best, 3.0 at indices 2 and 4: the lower index wins.
    fitness = [1.0, NEG_INF, 3.0, 0.5, 3.0, NEG_INF]
    for seed in range(50):
        assert ops.tournament(np.random.default_rng(seed), fitness, 6) == 2


def test_tournament_is_best_of_replayed_group():
    fitness = np.array([1.0, NEG_INF, 3.0, 0.5, 3.0, NEG_INF, 2.0, NEG_INF])
    for seed in range(200):
        got = ops.tournament(np.random.default_rng(seed), fitness, 3)
        group = np.random.default_rng(seed).choice(8, size=3, replace=False)
        assert len(set(group.tolist())) == 3
        assert got in group
        best = fitness[group].max()
        assert fitness[got] == best
        assert got == min(i for i in group if fitness[i] == best)
        if np.isfinite(fitness[group]).any():
            assert np.isfinite(fitness[got])


def test_tournament_never_picks_failed_over_finite():
    for seed in range(50):
        rng = np.random.default_rng(seed)
        assert ops.tournament(rng, [NEG_INF, -5.0], 2) == 1
        assert ops.tournament(rng, [np.nan, NEG_INF, -1e9], 3) == 2
    # All failed: deterministic lowest index.
    assert ops.tournament(np.random.default_rng(0), [NEG_INF, NEG_INF], 2) == 0
    with pytest.raises(ValueError):
        ops.tournament(np.random.default_rng(0), [1.0, 2.0], 3)


def test_tournament_pairs_replay():
    fitness = np.array([0.1, 0.9, 0.3, NEG_INF, 0.5, 0.7])
    got = ops.tournament_pairs(np.random.default_rng(7), fitness, 2, 4)
    replay = np.random.default_rng(7)
    want = [[ops.tournament(replay, fitness, 2) for _ in range(2)] for _ in range(4)]
    assert got.shape == (4, 2)
    assert got.tolist() == want


def test_random_groups_partition_sizes():
    groups = ops.random_groups(np.random.default_rng(3), 10, 3)
    assert [len(g) for g in groups] == [4, 3, 3]
    assert sorted(np.concatenate(groups).tolist()) == list(range(10))
    perm = np.random.default_rng(3).permutation(10)
    assert np.concatenate(groups).tolist() == perm.tolist()
    assert [len(g) for g in ops.random_groups(np.random.default_rng(0), 100, 10)] == [10] * 10


def test_group_winners_replayed_partition():
    fitness = np.array([5.0, 1.0, NEG_INF, 7.0, 7.0, 2.0, 0.0, 3.0])
    got = ops.group_winners(np.random.default_rng(11), fitness, 3)
    groups = np.array_split(np.random.default_rng(11).permutation(8), 3)
    want = []
    for group in groups:
        best = fitness[group].max()
        want.append(min(i for i in group if fitness[i] == best))
    assert got.tolist() == want
    # One group: the global best (7.0 at 3 and 4 -> 3); one per individual: all of them.
    assert ops.group_winners(np.random.default_rng(0), fitness, 1).tolist() == [3]
    singles = ops.group_winners(np.random.default_rng(5), fitness, 8)
    assert singles.tolist() == np.random.default_rng(5).permutation(8).tolist()


def test_random_pairs_distinct_and_replayed():
    winners = np.array([4, 9, 2, 7])
    got = ops.random_pairs(np.random.default_rng(2), winners, 200)
    assert got.shape == (200, 2)
    assert np.all(got[:, 0] != got[:, 1])
    assert set(got.ravel().tolist()) <= set(winners.tolist())
    replay = np.random.default_rng(2)
    a = replay.integers(0, 4, size=200)
    b = replay.integers(0, 3, size=200)
    b = b + (b >= a)
    assert got.tolist() == np.stack([winners[a], winners[b]], axis=1).tolist()
    two = ops.random_pairs(np.random.default_rng(0), [3, 8], 20)
    assert sorted(map(sorted, two.tolist())) == [[3, 8]] * 20
    with pytest.raises(ValueError):
        ops.random_pairs(np.random.default_rng(0), [3], 1)


# ------------------------------------------------------------------------ crossover


def test_uniform_crossover_extremes():
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(ops.uniform_crossover(rng, MAIN, SECOND, 0.0), MAIN)
    np.testing.assert_array_equal(ops.uniform_crossover(rng, MAIN, SECOND, 1.0), SECOND)


def test_uniform_crossover_scripted_and_replayed_mask():
    draws = np.array([[0.1, 0.7, 0.5, 0.49, 0.9], [0.0, 0.6, 0.2, 0.8, 0.3]])
    rng = Scripted(("random", draws))
    got = ops.uniform_crossover(rng, MAIN, SECOND, 0.5)
    want = np.array([[9.0, 2.0, 6.0, 7.0, 5.0], [12.0, 10.0, 11.0, 10.0, 10.0]])
    np.testing.assert_array_equal(got, want)
    assert rng.done()

    got = ops.uniform_crossover(np.random.default_rng(4), MAIN, SECOND, 0.3)
    mask = np.random.default_rng(4).random(MAIN.shape) < 0.3
    np.testing.assert_array_equal(got, np.where(mask, SECOND, MAIN))


def test_motion_range_hand_computed():
    lo, hi = ops.motion_range(MAIN)
    # Row 0 half-widths: j=0 uses the wrap move from j=4 (|0-5|=5); j=4 the move to j=0.
    np.testing.assert_array_equal(lo[0], [-5.0, -2.0, 2.0, 4.0, 0.0])
    np.testing.assert_array_equal(hi[0], [5.0, 6.0, 10.0, 6.0, 10.0])
    np.testing.assert_array_equal(lo[1], [10.0] * 5)  # plateau: no motion
    lo, hi = ops.motion_range(MAIN, min_range=1.5)
    np.testing.assert_array_equal(lo[0], [-5.0, -2.0, 2.0, 3.5, 0.0])
    np.testing.assert_array_equal(hi[0], [5.0, 6.0, 10.0, 6.5, 10.0])
    np.testing.assert_array_equal(lo[1], [8.5] * 5)
    np.testing.assert_array_equal(hi[1], [11.5] * 5)


def test_constrained_crossover_clamps_to_limits():
    rng = np.random.default_rng(0)
    got = ops.constrained_uniform_crossover(rng, MAIN, SECOND, p_second=1.0, min_range=1.5)
    want = np.array(
        [
            [5.0, -2.0, 3.0, 6.5, 10.0],  # 9 -> hi at wrap j=0, 11 -> hi at wrap j=4
            [11.5, 9.0, 11.0, 8.5, 10.0],  # plateau range 10 +- 1.5
        ]
    )
    np.testing.assert_array_equal(got, want)
    got0 = ops.constrained_uniform_crossover(rng, MAIN, SECOND, p_second=1.0)
    np.testing.assert_array_equal(got0[1], MAIN[1])  # plateau, no min_range: pinned
    np.testing.assert_array_equal(got0[0], [5.0, -2.0, 3.0, 6.0, 10.0])
    np.testing.assert_array_equal(
        ops.constrained_uniform_crossover(rng, MAIN, SECOND, p_second=0.0), MAIN
    )


def test_constrained_crossover_replayed_mask():
    got = ops.constrained_uniform_crossover(np.random.default_rng(9), MAIN, SECOND, 0.5, 1.5)
    mask = np.random.default_rng(9).random(MAIN.shape) < 0.5
    clamped = np.array([[5.0, -2.0, 3.0, 6.5, 10.0], [11.5, 9.0, 11.0, 8.5, 10.0]])
    np.testing.assert_array_equal(got, np.where(mask, clamped, MAIN))
    # Same draws as uniform crossover: equal wherever the second gene was in range.
    plain = ops.crossover(np.random.default_rng(9), MAIN, SECOND, "uniform", 0.5)
    assert np.all((got == plain) | mask)


def test_crossover_rejects_shape_mismatch_and_unknown_kind():
    with pytest.raises(ValueError):
        ops.uniform_crossover(np.random.default_rng(0), MAIN, MAIN[:, :4])
    with pytest.raises(ValueError):
        ops.crossover(np.random.default_rng(0), MAIN, SECOND, "one-point")


# ------------------------------------------------------------------------- mutation


def test_prob_individual_mutated():
    assert ops.prob_individual_mutated(0.05, 40) == 1 - 0.95**40
    assert ops.prob_individual_mutated(0.0, 40) == 0.0
    assert ops.prob_individual_mutated(1.0, 1) == 1.0
    # Thesis 4.5: 5-10 % per gene gives about 87-99 % per individual (n = 40).
    assert 0.87 < ops.prob_individual_mutated(0.05, 40) < ops.prob_individual_mutated(0.1, 40)
    assert ops.prob_individual_mutated(0.1, 40) < 0.99


def test_single_mutation_scripted_clips_gaussian():
    # Genes 0 and 3 mutated (draw < 0.5); g = 0.5 and -2.0 (clipped to -1).
    rng = Scripted(
        ("random", [[0.0, 0.9, 0.5, 0.1]]),
        ("standard_normal", [[0.5, 7.0, 7.0, -2.0]]),
    )
    got = ops.single_mutation(rng, G14, rate=0.5, sigma=3.0)
    np.testing.assert_array_equal(got, [[1.5, 4.0, 4.0, 7.0]])
    assert rng.done()


def test_group_mutation_scripted_neighbours_add_and_wrap():
    # k0 = 1.5 and k3 = -3; with fraction 1/2 each neighbour (periodic) gets k / 2:
    # j0: 1.5 - 1.5 (from j3 via the wrap), j1: +0.75, j2: -1.5, j3: -3 + 0.75.
    rng = Scripted(
        ("random", [[0.0, 0.9, 0.5, 0.1]]),
        ("standard_normal", [[0.5, 7.0, 7.0, -2.0]]),
    )
    got = ops.group_mutation(rng, G14, rate=0.5, sigma=3.0, neighbour_fraction=0.5)
    np.testing.assert_array_equal(got, [[0.0, 4.75, 2.5, 7.75]])
    assert rng.done()


def test_group_mutation_rate_one_replayed_third():
    got = ops.group_mutation(np.random.default_rng(1), G14, rate=1.0, sigma=2.0)
    replay = np.random.default_rng(1)
    replay.random(G14.shape)
    k = 2.0 * np.clip(replay.standard_normal(G14.shape)[0], -1.0, 1.0)
    # Reference by loops: each mutated gene moves by k, its neighbours by k / 3.
    want = G14[0].copy()
    for j in range(4):
        want[j] += k[j]
        want[(j - 1) % 4] += k[j] / 3
        want[(j + 1) % 4] += k[j] / 3
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-12)
    single = ops.single_mutation(np.random.default_rng(1), G14, rate=1.0, sigma=2.0)
    np.testing.assert_allclose(single[0], G14[0] + k, rtol=0, atol=0)


def test_group_mutation_short_cycles_count_each_neighbour_once():
    steps = [[1.0, 0.0]]  # T = 2: gene 1's only neighbour is gene 0
    rng = Scripted(("random", [[0.0, 0.9]]), ("standard_normal", steps))
    got = ops.group_mutation(rng, [[0.0, 0.0]], 0.5, 1.0, neighbour_fraction=0.5)
    np.testing.assert_array_equal(got, [[1.0, 0.5]])
    rng = Scripted(("random", [[0.0]]), ("standard_normal", [[1.0]]))
    np.testing.assert_array_equal(ops.group_mutation(rng, [[3.0]], 0.5, 1.0), [[4.0]])


def test_constrained_mutation_scripted():
    # Averages of |moves| in/out (periodic): j0 (10 + 4)/2 = 7, j1 (4 + 0)/2 = 2 -> 2.5
    # (min_step), j2 (0 + 6)/2 = 3, j3 (6 + 10)/2 = 8. u = .5, .4, 0, .25 and
    # s = +, -, +, -  ->  k = 3.5, -1, 0, -2. Fraction 1/2 to each neighbour.
    rng = Scripted(
        ("random", [[0.0, 0.0, 0.0, 0.0]]),
        ("random", [[0.5, 0.4, 0.0, 0.25]]),
        ("random", [[0.5, 0.2, 0.9, 0.4999]]),
    )
    got = ops.constrained_mutation(rng, G14, rate=1.0, neighbour_fraction=0.5, min_step=2.5)
    np.testing.assert_array_equal(got, [[2.0, 4.75, 2.5, 9.75]])
    assert rng.done()


def test_constrained_mutation_uses_original_averages():
    # Only gene 0 mutated with u = 1, s = +: k = 7 from the ORIGINAL genome; its
    # neighbours j3 and j1 move by 7 / 2 regardless of gene 0's new value.
    rng = Scripted(
        ("random", [[0.0, 0.9, 0.9, 0.9]]),
        ("random", [[1.0, 1.0, 1.0, 1.0]]),
        ("random", [[0.7, 0.7, 0.7, 0.7]]),
    )
    got = ops.constrained_mutation(rng, G14, rate=0.5, neighbour_fraction=0.5)
    np.testing.assert_array_equal(got, [[7.0, 7.5, 4.0, 13.5]])


def test_constrained_mutation_rate_one_replayed():
    got = ops.constrained_mutation(np.random.default_rng(8), G14, rate=1.0, min_step=1.0)
    replay = np.random.default_rng(8)
    replay.random(G14.shape)
    u = replay.random(G14.shape)[0]
    s = np.where(replay.random(G14.shape)[0] < 0.5, -1.0, 1.0)
    k = s * u * np.array([7.0, 2.0, 3.0, 8.0])
    want = G14[0].copy()
    for j in range(4):
        want[j] += k[j]
        want[(j - 1) % 4] += k[j] / 3
        want[(j + 1) % 4] += k[j] / 3
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-12)


def test_rate_zero_leaves_genome_unchanged():
    for kind in ops.MUTATIONS:
        got = ops.mutate(np.random.default_rng(0), MAIN, kind, 0.0, 5.0, min_step=3.0)
        np.testing.assert_array_equal(got, MAIN)
    with pytest.raises(ValueError):
        ops.mutate(np.random.default_rng(0), MAIN, "swap", 0.1, 1.0)
    with pytest.raises(ValueError):
        ops.single_mutation(np.random.default_rng(0), MAIN, 1.5, 1.0)


def test_mutate_dispatches_with_same_draws():
    rate_sigma = (0.5, 2.0)
    assert np.array_equal(
        ops.mutate(np.random.default_rng(3), MAIN, "single", *rate_sigma),
        ops.single_mutation(np.random.default_rng(3), MAIN, *rate_sigma),
    )
    assert np.array_equal(
        ops.mutate(np.random.default_rng(3), MAIN, "group", *rate_sigma, neighbour_fraction=0.25),
        ops.group_mutation(np.random.default_rng(3), MAIN, *rate_sigma, 0.25),
    )
    assert np.array_equal(
        ops.mutate(np.random.default_rng(3), MAIN, "constrained", 0.5, 99.0, 0.25, 1.0),
        ops.constrained_mutation(np.random.default_rng(3), MAIN, 0.5, 0.25, 1.0),
    )


def test_cycle_closure_exact():
    genome = np.array([[0.0, 1.0, 2.0, 8.0], [5.0, 5.0, 5.0, 1.0]])
    np.testing.assert_array_equal(ops.closure_gap(genome), [8.0, -4.0])
    half = ops.cycle_closure(genome, 0.5)
    np.testing.assert_array_equal(half, [[2.0, 1.0, 2.0, 6.0], [4.0, 5.0, 5.0, 2.0]])
    np.testing.assert_array_equal(ops.closure_gap(half), [4.0, -2.0])
    full = ops.cycle_closure(genome, 1.0)
    np.testing.assert_array_equal(full, [[4.0, 1.0, 2.0, 4.0], [3.0, 5.0, 5.0, 3.0]])
    np.testing.assert_array_equal(ops.closure_gap(full), [0.0, 0.0])
    np.testing.assert_array_equal(ops.cycle_closure(genome, 0.0), genome)
    with pytest.raises(ValueError):
        ops.cycle_closure(genome, 1.5)


def test_clip_genome_scalar_and_per_motor():
    np.testing.assert_array_equal(
        ops.clip_genome(MAIN, 1.0, 9.0),
        [[1.0, 2.0, 6.0, 5.0, 5.0], [9.0] * 5],
    )
    np.testing.assert_array_equal(
        ops.clip_genome(MAIN, [3.0, 11.0], [5.5, 12.0]),
        [[3.0, 3.0, 5.5, 5.0, 5.0], [11.0] * 5],
    )
    population = np.stack([MAIN, SECOND])
    assert ops.clip_genome(population, [3.0, 11.0], [5.5, 12.0]).shape == (2, 2, 5)
    with pytest.raises(ValueError):
        ops.clip_genome(MAIN, 2.0, 1.0)


# ------------------------------------------------------------------- initialisation


def test_mutated_copies_keeps_base_and_replays():
    got = ops.mutated_copies(np.random.default_rng(6), MAIN, 5, "group", 0.3, 2.0)
    assert got.shape == (5, 2, 5)
    np.testing.assert_array_equal(got[0], MAIN)
    replay = np.random.default_rng(6)
    for p in range(1, 5):
        np.testing.assert_array_equal(got[p], ops.mutate(replay, MAIN, "group", 0.3, 2.0))
    # A high initial rate mutates every copy.
    high = ops.mutated_copies(np.random.default_rng(6), G14, 4, "constrained", 1.0, 0.0)
    assert all(not np.array_equal(high[p], G14) for p in range(1, 4))
    one = ops.mutated_copies(np.random.default_rng(0), G14, 1, "single", 1.0, 1.0)
    assert one.shape == (1, 1, 4)


def test_random_population_bounds_and_replay():
    got = ops.random_population(np.random.default_rng(5), 3, [0.0, 100.0], [10.0, 101.0], (2, 4))
    assert got.shape == (3, 2, 4)
    r = np.random.default_rng(5).random((3, 2, 4))
    want = np.stack([r[:, 0] * 10.0, 100.0 + r[:, 1]], axis=1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all((got[:, 0] >= 0) & (got[:, 0] < 10) & (got[:, 1] >= 100) & (got[:, 1] < 101))
    scalar = ops.random_population(np.random.default_rng(5), 3, 0.0, 1.0, (2, 4))
    np.testing.assert_array_equal(scalar, r)


# ------------------------------------------------------------------------ offspring


def test_make_child_draw_order_closure_and_clip():
    child = ops.make_child(
        np.random.default_rng(12),
        MAIN,
        SECOND,
        crossover_kind="constrained",
        mutation_kind="group",
        rate=0.4,
        sigma=3.0,
        min_range=1.5,
        closure_strength=1.0,
        lo=0.0,
        hi=11.0,
    )
    replay = np.random.default_rng(12)
    want = ops.constrained_uniform_crossover(replay, MAIN, SECOND, 0.5, 1.5)
    want = ops.group_mutation(replay, want, 0.4, 3.0)
    want = np.clip(ops.cycle_closure(want, 1.0), 0.0, 11.0)
    np.testing.assert_array_equal(child, want)
    with pytest.raises(ValueError):
        ops.make_child(np.random.default_rng(0), MAIN, SECOND, lo=0.0)


# ------------------------------------------------------- determinism and purity

RANDOM_CALLS = {
    "tournament": lambda rng, a: ops.tournament(rng, a[0], 3),
    "tournament_pairs": lambda rng, a: ops.tournament_pairs(rng, a[0], 3, 4),
    "group_winners": lambda rng, a: ops.group_winners(rng, a[0], 2),
    "random_pairs": lambda rng, a: ops.random_pairs(rng, np.array([1, 3, 4]), 5),
    "uniform": lambda rng, a: ops.uniform_crossover(rng, a[1], a[2]),
    "constrained_crossover": lambda rng, a: ops.constrained_uniform_crossover(
        rng, a[1], a[2], 0.5, 1.0
    ),
    "single": lambda rng, a: ops.single_mutation(rng, a[1], 0.5, 2.0),
    "group": lambda rng, a: ops.group_mutation(rng, a[1], 0.5, 2.0),
    "constrained": lambda rng, a: ops.constrained_mutation(rng, a[1], 0.5, min_step=1.0),
    "mutated_copies": lambda rng, a: ops.mutated_copies(rng, a[1], 4, "constrained", 0.5, 0.0),
    "random_population": lambda rng, a: ops.random_population(rng, 3, 0.0, 1.0, (2, 5)),
    "make_child": lambda rng, a: ops.make_child(rng, a[1], a[2], closure_strength=0.5),
}


@pytest.mark.parametrize("name", sorted(RANDOM_CALLS))
def test_same_seed_same_output_and_inputs_untouched(name):
    fitness = np.array([0.2, NEG_INF, 0.9, 0.9, np.nan, 0.1])
    args = (fitness, MAIN.copy(), SECOND.copy())
    before = [arg.copy() for arg in args]
    first = RANDOM_CALLS[name](np.random.default_rng(21), args)
    second = RANDOM_CALLS[name](np.random.default_rng(21), args)
    np.testing.assert_array_equal(first, second)
    for arg, old in zip(args, before, strict=True):
        np.testing.assert_array_equal(arg, old)
    if isinstance(first, np.ndarray) and first.dtype == np.float64:
        assert not any(np.shares_memory(first, arg) for arg in args)


@pytest.mark.parametrize(
    "fn",
    [
        lambda g: ops.cycle_closure(g, 0.0),
        lambda g: ops.cycle_closure(g, 1.0),
        lambda g: ops.clip_genome(g, -100.0, 100.0),
        lambda g: ops.motion_range(g, 1.0)[0],
        lambda g: ops.mutate(np.random.default_rng(0), g, "single", 0.0, 1.0),
    ],
)
def test_deterministic_ops_return_new_arrays(fn):
    genome = MAIN.copy()
    out = fn(genome)
    np.testing.assert_array_equal(genome, MAIN)
    assert not np.shares_memory(out, genome)
