"""The warp backend on Warp's CPU device (the same kernels as on a GPU, a tiny batch).

The contract of issue 14, measured here on a small mixed population (GA generation 0
of the original gait, gentle and bold mutations, so that some walk and some fall):
fitness ranks agree with the CPU backend (Spearman >= 0.95) at both masses, fall
decisions agree on >= 95 % of candidates, a batch gives the same bits every time, and a
run on warp resumes to the same result (tests/evolve/test_warp_run.py). Bigger
measurements: ``benchmarks/warp_agreement.py``.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import spearmanr

from evogait.evaluate import EvalSpec, make_evaluator
from evogait.evolve import ga
from evogait.evolve.config import parse_config
from evogait.evolve.problem import TickMatrix, run_eval_spec
from evogait.gait import load_gait_file, original_gait
from evogait.robot.params import RobotParams
from evogait.robust.config import RandomiseConfig
from evogait.robust.sampler import variants
from evogait.sim.rollout import MAX_HEIGHT_M, Simulator
from evogait.sim.scenario import Scenario
from evogait.sim.warp_rollout import WarpSimulator  # the dev install has the gpu extra

N = 12  # candidates per mass: half gentle (walk), half bold (many fall at 1.7 kg)


def _population() -> tuple:
    search = {"population_size": N // 2, "num_elites": 1, "tournament_size": 2}
    cfg = parse_config({"search": search})
    problem = TickMatrix(original_gait(), cfg.search.num_timestamps)
    base = problem.encode(problem.template)
    gentle = ga.initial_population(np.random.default_rng(0), cfg.search, base)
    bold_cfg = parse_config(
        {
            "search": {
                "population_size": N // 2,
                "num_elites": 1,
                "tournament_size": 2,
                "mutation": "group",
                "mutation_sigma": 20.0,
                "init": {"mutation_rate": 0.5},
            }
        }
    )
    bold = ga.initial_population(np.random.default_rng(1), bold_cfg.search, base)
    spec = replace(run_eval_spec(cfg, problem), num_cycles=1)
    return spec, np.concatenate([gentle, bold])


@pytest.fixture(scope="module")
def population():
    return _population()


@pytest.fixture(scope="module")
def warp_eval():
    with make_evaluator("warp", 1, device="cpu") as evaluate:
        yield evaluate


@pytest.mark.parametrize("mass_kg", [0.58, 1.7])
def test_fitness_ranks_and_falls_agree_with_the_cpu_backend(population, warp_eval, mass_kg):
    spec, genomes = population
    with make_evaluator("threads", 2) as cpu:
        f_cpu, m_cpu = cpu(spec, genomes, mass_kg)
    f_warp, m_warp = warp_eval(spec, genomes, mass_kg)
    rho = spearmanr(f_cpu, f_warp).statistic
    falls = np.mean([a["fell"] == b["fell"] for a, b in zip(m_cpu, m_warp, strict=True)])
    print(f"{mass_kg} kg: spearman {rho:.4f}, falls agree {falls:.0%}, "
          f"fell cpu {sum(m['fell'] for m in m_cpu)} warp {sum(m['fell'] for m in m_warp)}, "
          f"max |dF| {np.abs(f_cpu - f_warp).max():.4f}")  # fmt: skip
    assert rho >= 0.95
    assert falls >= 0.95
    assert not any(m["unstable"] for m in m_warp)
    if mass_kg == 1.7:  # the population is one that tests the fall decisions
        assert 0 < sum(m["fell"] for m in m_cpu) < N
    # Same metrics, same keys, the same simulated length to the step.
    for a, b in zip(m_cpu, m_warp, strict=True):
        assert a.keys() == b.keys()
        if not a["fell"] and not b["fell"]:
            assert a["sim_steps"] == b["sim_steps"]
            assert abs(a["dx_m"] - b["dx_m"]) < 0.02


def test_robust_variants_are_one_batch_and_agree_with_the_cpu_backend(population, warp_eval):
    spec, genomes = population
    spec = replace(spec, robust=spec.robust.model_copy(update={"trials": 3}), variant_key=(0, 0, 0))
    assert spec.num_trials == 3
    with make_evaluator("threads", 2) as cpu:
        f_cpu, m_cpu = cpu(spec, genomes[:6], 1.7)
    f_warp, m_warp = warp_eval(spec, genomes[:6], 1.7)
    trial_cpu = np.array([m["trial_fitness"] for m in m_cpu]).ravel()
    trial_warp = np.array([m["trial_fitness"] for m in m_warp]).ravel()
    assert spearmanr(trial_cpu, trial_warp).statistic >= 0.95
    assert spearmanr(f_cpu, f_warp).statistic >= 0.9  # 6 aggregates: one swap is 0.94
    assert [m["trials"] for m in m_warp] == [3] * 6


def test_a_batch_gives_the_same_bits_every_time(population, warp_eval):
    spec, genomes = population
    a = warp_eval(spec, genomes[N // 2 : N // 2 + 4], 1.7)
    b = warp_eval(spec, genomes[N // 2 : N // 2 + 4], 1.7)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]


def test_each_world_plays_its_own_variant_whatever_shares_its_batch():
    # Batched model fields: world w must get variant w's masses, gains, friction,
    # gravity; a backlash variant has more joints and goes to a model of its own.
    gaits = [original_gait()]
    sc = Scenario(robot=RobotParams(mass_kg=1.7), duration_s=2.0, chunk_s=0.5)
    robots = variants((3, 0, 0), 2, RandomiseConfig(), sc.robot)
    robots.append(replace(sc.robot, servo=replace(sc.robot.servo, backlash_rad=0.008)))
    sim = WarpSimulator("cpu")
    together = sim.run_variants(gaits, sc, robots)
    for k, robot in enumerate(robots):
        (alone,) = sim.run(gaits, replace(sc, robot=robot))
        np.testing.assert_array_equal(together[k][0].p_pos, alone.p_pos)
        np.testing.assert_array_equal(together[k][0].qpos, alone.qpos)
    ends = {float(t[0].p_pos[-1, 0]) for t in together}
    assert len(ends) == len(robots)  # they are different robots


@pytest.mark.parametrize(
    "servo",
    [
        {"moving_speed": 10},  # 0.12 rad/s: the command ramps toward each goal, lagging
        {"control_period_s": 0.0, "latency_s": 0.005, "quantise_goals": False},  # continuous
    ],
)
def test_the_goal_chain_matches_the_cpu_one(servo):
    gait = original_gait()
    base = RobotParams(mass_kg=1.7)
    sc = Scenario(robot=replace(base, servo=replace(base.servo, **servo)), duration_s=2.0)
    (w,) = WarpSimulator("cpu").run([gait], sc)
    with Simulator(1) as sim:
        (c,) = sim.run([gait], sc)
    assert w.num_samples == c.num_samples and not w.unstable
    np.testing.assert_array_equal(w.target, c.target)
    assert np.abs(w.qpos - c.qpos).max() < 0.01  # rad; a wrong goal or ramp is ~0.1-1
    assert np.abs(w.p_pos - c.p_pos).max() < 0.002


def test_a_thrown_robot_is_flagged_as_on_the_cpu():
    gait = load_gait_file(Path(__file__).parents[1] / "sim/data/thrown.json")
    sc = Scenario(robot=RobotParams(mass_kg=1.7), duration_s=3.0)
    (t,) = WarpSimulator("cpu").run([gait], sc)
    # Its interpenetrating first pose makes more contacts than a world holds on Warp
    # (CPU MuJoCo throws it instead): unstable either way, nothing recorded after.
    assert t.unstable and t.error.startswith(("non-physical motion", "unstable physics"))
    assert t.num_samples == 0 or (t.p_pos[:, 2] <= MAX_HEIGHT_M).all()
    with make_evaluator("warp", 1, device="cpu") as evaluate:
        fitness, metrics = evaluate(EvalSpec(duration_s=3.0), [gait], 1.7)
    assert fitness[0] == float("-inf") and metrics[0]["unstable"]


def test_without_mujoco_warp_the_backend_is_one_line_and_exit_2(tmp_path):
    code = (
        "import sys; sys.modules['mujoco_warp'] = None\n"
        "from evogait.cli import main\n"
        f"sys.argv = ['evogait', 'evolve', '--backend', 'warp', '--out', {str(tmp_path / 'r')!r}]\n"
        "sys.exit(main())\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and 'pip install "evogait[gpu]"' in lines[0], r.stderr
    assert not (tmp_path / "r").exists()


@pytest.mark.filterwarnings("ignore:warp. no GPU found")  # the default device, here the CPU
def test_robustness_plays_every_variant_in_one_warp_batch():
    from evogait.robust import robustness

    base = RobotParams(mass_kg=1.7)
    kw = {"num_cycles": 1, "sensitivity_steps": 0}
    cpu = robustness(original_gait(), 4, base, seed=2, **kw)
    warp = robustness(original_gait(), 4, base, seed=2, backend="warp", **kw)
    assert warp["survived"] == cpu["survived"]
    for a, b in zip(cpu["per_trial"], warp["per_trial"], strict=True):
        assert a["survived"] == b["survived"] and abs(a["dx_m"] - b["dx_m"]) < 0.02


def test_a_device_this_machine_lacks_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "c.toml").write_text('[evaluation]\nbackend = "warp"\ndevice = "cuda:9"\n')
    cmd = [sys.executable, "-m", "evogait.cli", "evolve", str(tmp_path / "c.toml")]
    r = subprocess.run([*cmd, "--out", str(tmp_path / "r")], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    lines = [x for x in r.stderr.splitlines() if x.strip() and "CUDA warning" not in x]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert "warp device cuda:9 is not on this machine" in lines[0]
    assert not (tmp_path / "r").exists()
