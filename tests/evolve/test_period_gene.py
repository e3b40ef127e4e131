"""The time base as a gene (issue 13): its mapping, the servo-speed bound, the matrix's
period row, and runs that evolve the period resume bit-identically."""

from __future__ import annotations

import numpy as np
import pytest
from tiny_run import TINY, assert_same_run, interrupt_after_generation_1

from evogait import units
from evogait.evolve.config import ConfigError, parse_config
from evogait.evolve.problem import TickMatrix, make_run_problem, run_timebase
from evogait.evolve.runner import create_run, run_evolution
from evogait.evolve.tick_genome import gait_of
from evogait.evolve.timebase import TimeBase, followable_period_s, servo_speed_rad_s
from evogait.gait import MatrixGait, SinusoidGait, load_gait_file, original_gait
from evogait.robot.params import ServoParams
from evogait.transfer.calibration import DEFAULT_SPEED_CAP


def test_the_gene_maps_log_uniformly_onto_the_period_range():
    tb = TimeBase(min_s=0.5, max_s=8.0, speed_rad_s=5.0)
    # 8 / 0.5 = 16 = 2**4: each quarter of the gene range doubles the period.
    for q, period in enumerate([0.5, 1.0, 2.0, 4.0, 8.0]):
        assert tb.period_of(q * 1023 / 4) == pytest.approx(period, rel=1e-12)
        assert tb.gene_of(period) == pytest.approx(q * 1023 / 4, rel=1e-12)
    assert tb.period_of(-50.0) == 0.5 and tb.period_of(5000.0) == 8.0  # clipped genes
    with pytest.raises(ValueError):
        TimeBase(min_s=2.0, max_s=1.0, speed_rad_s=5.0)


def test_followable_period_is_the_fastest_joint_over_the_servo_speed():
    # A sine of amplitude A ticks at period T turns at most 2 pi A RAD_PER_TICK / T rad/s.
    amp = 100.0
    gait = SinusoidGait(a=[amp, 10.0], b=[1, 1], c=[0.0, 0.0], d=[512.0, 512.0],
                        motor_ids=(11, 13), period_s=1.0)  # fmt: skip
    expected = 2 * np.pi * amp * units.RAD_PER_TICK / 4.0
    assert followable_period_s(gait, 4.0) == pytest.approx(expected, rel=1e-3)
    tb = TimeBase(min_s=0.1, max_s=10.0, speed_rad_s=4.0)
    assert tb.played(gait, 0.2).period_s == pytest.approx(expected, rel=1e-3)  # clamped
    assert tb.played(gait, 3.0).period_s == 3.0  # slow enough: as asked
    still = MatrixGait(table=[[512.0, 512.0]], motor_ids=(11,))
    assert followable_period_s(still, 4.0) == 0.0


def test_the_servo_speed_is_the_no_load_speed_at_the_supply_or_the_register_cap():
    servo = ServoParams()
    assert servo_speed_rad_s(servo) == pytest.approx(59 * 2 * np.pi / 60 * 11.1 / 12)
    capped = ServoParams(moving_speed=100)  # 0.111 rpm per unit: 11.1 rpm
    assert servo_speed_rad_s(capped) == pytest.approx(100 * 0.111 * 2 * np.pi / 60, rel=1e-3)


def test_the_matrix_period_row_decodes_its_mean_and_leaves_the_thesis_genome_alone():
    gait = original_gait(seconds_per_phase=0.3)
    plain = TickMatrix(gait, 40)
    tb = TimeBase(min_s=0.5, max_s=8.0, speed_rad_s=100.0)  # fast servos: no clamp
    timed = TickMatrix(gait, 40, timebase=tb)
    genome = timed.encode(gait)
    assert genome.shape == (11, 40) == timed.genome_shape
    np.testing.assert_array_equal(genome[:-1], plain.encode(gait))
    assert timed.decode(genome).period_s == pytest.approx(gait.period_s)
    genome[-1] = np.linspace(0, 1023 / 2, 40)  # mean 255.75: a quarter of the range -> 1 s
    decoded = timed.decode(genome)
    assert decoded.period_s == pytest.approx(1.0)
    np.testing.assert_array_equal(decoded.table, plain.decode(genome[:-1]).table)
    assert plain.decode(genome[:-1]) == gait_of(genome[:-1], gait)


def test_period_config_checks_and_the_run_time_base():
    cfg = parse_config({**TINY, "search": {"period": {"evolve": True, "min_s": 0.5}}})
    tb = run_timebase(cfg)
    assert (tb.min_s, tb.max_s) == (0.5, 12.0)
    # The default speed cap (the calibration's, in moving-speed units) is below the AX-12's
    # top speed; the gene keeps 23/24 of it (a 24 ms step may wait 23 ms) less one tick
    # per 23 ms step of headroom for whole-tick goals.
    assert cfg.search.period.speed_cap == DEFAULT_SPEED_CAP
    assert cfg.search.period.whole_ms_waits
    headroom = units.RAD_PER_TICK / 0.023
    cap = DEFAULT_SPEED_CAP * 0.111 * 2 * np.pi / 60
    assert tb.speed_rad_s == pytest.approx(cap * 23 / 24 - headroom)
    assert tb.speed_rad_s < servo_speed_rad_s(ServoParams())
    # Runs written before the wait margin kept one tick per step only, as they searched.
    old = parse_config({**TINY, "search": {"period": {"evolve": True, "whole_ms_waits": False}}})
    assert run_timebase(old).speed_rad_s == pytest.approx(cap - headroom)
    fast = parse_config({**TINY, "search": {"period": {"evolve": True, "speed_cap": 1023}}})
    top = servo_speed_rad_s(ServoParams()) - headroom
    assert run_timebase(fast).speed_rad_s == pytest.approx(top)
    assert run_timebase(parse_config(TINY)) is None
    with pytest.raises(ConfigError, match="search.period") as exc:
        parse_config({"search": {"period": {"min_s": 3.0, "max_s": 2.0}}})
    assert "\n" not in str(exc.value)


def test_a_run_of_cycles_is_refused_when_its_longest_period_is_hours(tmp_path):
    cfg = parse_config({**TINY, "num_cycles": 100,
                        "search": {"period": {"evolve": True, "max_s": 300.0}}})  # fmt: skip
    with pytest.raises(ConfigError, match="periods up to 300"):
        create_run(cfg, tmp_path / "r")
    timed = parse_config({**TINY, "num_cycles": 100, "simulation": {"duration_s": 2.0},
                          "search": {"period": {"evolve": True, "max_s": 300.0}}})  # fmt: skip
    assert create_run(timed, tmp_path / "t").is_dir()  # plays 2 s whatever the period


TIMED = {
    **TINY,
    "simulation": {"duration_s": 2.0},
    "fitness": {"distance": "speed"},
    "search": {"period": {"evolve": True, "min_s": 1.0, "max_s": 6.0}},
}


@pytest.mark.parametrize("strategy", ["thesis_ga", "cmaes"])
def test_an_evolving_period_run_resumes_bit_identically(tmp_path, strategy):
    cfg = parse_config({**TIMED, "strategy": strategy})
    ref = create_run(cfg, tmp_path / "ref")
    run_evolution(ref)
    run = create_run(cfg, tmp_path / "run")
    interrupt_after_generation_1(run)
    run_evolution(run, execution={"backend": "processes", "workers": 2})
    assert_same_run(ref, run)
    best = load_gait_file(ref / "best.json")
    problem = make_run_problem(cfg, original_gait(seconds_per_phase=0.3))
    assert problem.genome_shape == (11, 40)
    assert 1.0 <= best.period_s <= 6.0


def test_a_gait_clamped_to_the_speed_cap_plays_on_the_robot_without_lagging():
    from evogait.evolve.oscillator import Oscillator
    from evogait.transfer.calibration import Calibration
    from evogait.transfer.playback import make_plan, speed_shortfall

    cfg = parse_config({**TINY, "search": {"representation": "oscillator",
                                           "period": {"evolve": True}}})  # fmt: skip
    problem = make_run_problem(cfg, original_gait())
    assert isinstance(problem, Oscillator)
    rng = np.random.default_rng(11)
    for _ in range(5):  # wide random gaits asked to play at the shortest period
        genome = rng.uniform(0, 1023, problem.genome_shape)
        genome[0, -1] = 0.0
        gait = problem.decode(genome)
        assert gait.period_s > cfg.search.period.min_s  # the cap, not the gene, decided
        assert speed_shortfall(make_plan(gait, Calibration(), clamp=True)) is None
