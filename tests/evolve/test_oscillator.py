"""The oscillator genome (issue 13): mirror symmetry, gene ranges, encode/decode, runs."""

from __future__ import annotations

import numpy as np
import pytest
from tiny_run import TINY, assert_same_run, interrupt_after_generation_1

from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.evolve.config import parse_config
from evogait.evolve.oscillator import SAMPLES, Oscillator, joint_groups
from evogait.evolve.problem import make_run_problem
from evogait.evolve.runner import create_run, run_evolution
from evogait.evolve.timebase import TimeBase
from evogait.gait import load_gait_file, original_gait
from evogait.gait.mirror import mirror_sign
from evogait.robot import default_robot

SPEC = default_robot()
READY = np.array(SPEC.ready_pose_ticks, dtype=float)[SPEC.index(list(range(9, 19)))]


def test_every_type_a_leg_pair_mirrors_with_a_sign_flip():
    # Pitch: the left axis is the right one reversed (+y vs -y); roll: the same axis
    # (+x), which the sagittal mirror reverses. Either way a mirrored move is -delta.
    pairs = [(9, 10), (11, 12), (13, 14), (15, 16), (17, 18)]
    assert [mirror_sign(SPEC, right, left) for right, left in pairs] == [-1.0] * 5
    groups = joint_groups(original_gait(), symmetric=True)
    assert groups == ((0, 1, -1.0), (2, 3, -1.0), (4, 5, -1.0), (6, 7, -1.0), (8, 9, -1.0))
    assert len(joint_groups(original_gait(), symmetric=False)) == 10


def genes(offset, amps, phases):
    """One group's genes from an offset in [-1, 1] and amplitude/phase fractions."""
    out = [0.5 * (offset + 1.0)]
    for a, p in zip(amps, phases, strict=True):
        out += [a, p]
    return np.array(out) * 1023.0


def test_decode_is_the_harmonic_series_and_the_left_leg_is_the_mirrored_right_half_a_cycle_on():
    problem = Oscillator(original_gait(), harmonics=2, max_offset=200.0, max_amplitude=120.0)
    rng = np.random.default_rng(3)
    genome = np.concatenate(
        [
            genes(rng.uniform(-0.3, 0.3), rng.uniform(0, 0.5, 2), rng.uniform(0, 1, 2))
            for _ in range(5)
        ]  # fmt: skip
    )[None]
    assert genome.shape == problem.genome_shape == (1, 25)
    table = problem.decode(genome).table
    assert table.shape == (10, SAMPLES)
    x = 2 * np.pi * np.arange(SAMPLES) / SAMPLES
    g = genome.ravel() / 1023.0
    # Hip roll, the first group: right = ready + offset + sum_k A_k sin(k x + phi_k).
    off, a1, a2 = (2 * g[0] - 1) * 200, g[1] * 120, g[3] * 120
    p1, p2 = g[2] * 2 * np.pi, g[4] * 2 * np.pi
    right = READY[0] + off + a1 * np.sin(x + p1) + a2 * np.sin(2 * x + p2)
    np.testing.assert_allclose(table[0], right, atol=1e-9)
    half = SAMPLES // 2  # left(x) = ready_l - (right(x + pi) - ready_r)
    for r, left in [(0, 1), (2, 3), (4, 5), (6, 7), (8, 9)]:
        mirrored = READY[left] - (np.roll(table[r], -half) - READY[r])
        np.testing.assert_allclose(table[left], mirrored, atol=1e-9)


def test_encode_inverts_decode_and_the_gene_ranges_hold():
    tb = TimeBase(0.4, 12.0, 100.0)
    problem = Oscillator(original_gait(), harmonics=2, timebase=tb)
    rng = np.random.default_rng(5)
    genome = np.concatenate(
        [
            genes(rng.uniform(-0.5, 0.5), rng.uniform(0.05, 0.6, 2), rng.uniform(0.01, 0.99, 2))
            for _ in range(5)
        ]
        + [np.array([400.0])]  # fmt: skip
    )[None]
    gait = problem.decode(genome)
    assert gait.period_s == pytest.approx(tb.period_of(400.0))
    np.testing.assert_allclose(problem.encode(gait), genome, atol=1e-6)
    wild = problem.decode(np.full((1, 26), 1023.0))  # every offset and amplitude maximal
    assert wild.table.min() >= 0 and wild.table.max() <= 1023
    free = Oscillator(original_gait(), harmonics=3, symmetric=False)
    assert free.genome_shape == (1, 70)


def test_the_original_gait_fits_as_a_symmetric_two_harmonic_oscillator():
    problem = Oscillator(original_gait(), harmonics=2)
    fitted = problem.decode(problem.encode(original_gait()))
    assert fitted.period_s == original_gait().period_s
    table = original_gait().to_matrix(SAMPLES).table  # ticks already
    rms = np.sqrt(((fitted.table - table) ** 2).mean(axis=1))
    assert rms.max() < 30  # the original is near-symmetric and smooth: within 9 degrees


OSC = {
    **TINY,
    "simulation": {"duration_s": 2.0},
    "fitness": {"distance": "speed"},
    "search": {"representation": "oscillator", "period": {"evolve": True, "min_s": 1.0}},
}


@pytest.mark.parametrize("strategy", ["thesis_ga", "cmaes"])
def test_an_oscillator_run_from_scratch_resumes_bit_identically(tmp_path, strategy):
    cfg = parse_config({**OSC, "strategy": strategy, "init": {"source": "random"},
                        "cmaes": {"sigma0": 0.1}})  # fmt: skip
    assert make_run_problem(cfg, original_gait()).genome_shape == (1, 26)
    ref = create_run(cfg, tmp_path / "ref")
    run_evolution(ref)
    run = create_run(cfg, tmp_path / "run")
    interrupt_after_generation_1(run)
    run_evolution(run, execution={"backend": "processes", "workers": 2})
    assert_same_run(ref, run)
    best = load_gait_file(ref / "best.json")
    assert best.name == "matrix" and best.table.shape == (10, SAMPLES)


def test_a_walk_imported_from_a_roboplus_file_seeds_a_fast_walk_search(tmp_path):
    """The user's own motion file -> gait file -> `init.gait` of an oscillator run."""
    from pathlib import Path

    from evogait.cli import main

    mtn = Path(__file__).resolve().parents[1] / "regression/data/original.mtn"
    walk = tmp_path / "walk.json"
    assert main(["import", str(mtn), "--pages", "1-5", "--out", str(walk)]) == 0
    stages = [{"mass_kg": 1.7, "generations": 2}]
    cfg = parse_config({**OSC, "strategy": "cmaes", "init": {"gait": str(walk)},
                        "cmaes": {"sigma0": 0.02}, "stages": stages})  # fmt: skip
    problem = make_run_problem(cfg, load_gait_file(walk))
    start = problem.encode(load_gait_file(walk))
    run = create_run(cfg, tmp_path / "run")
    run_evolution(run)
    first = load_checkpoint(tmp_path / "run/checkpoints/s00_g000000.npz")
    np.testing.assert_array_equal(first["strategy_state"]["mean"], start)  # CMA starts there
    assert find_latest(run).name == "s00_g000001.npz" and (run / "best.json").is_file()
