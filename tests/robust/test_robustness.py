"""robustness() and `evogait robustness` with real MuJoCo (1-2 cycles, few trials)."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from evogait.cli import main
from evogait.errors import InputError
from evogait.gait import original_gait
from evogait.robot.params import FORMULA_SERVO, preset
from evogait.robust import PARAMETERS, RandomiseConfig, robustness, wilson_interval
from evogait.robust.robustness import outcome


def test_zero_width_ranges_repeat_the_nominal_rollout(zero_ranges):
    gait, base = original_gait(), preset("vrep")
    r = robustness(gait, 3, base, zero_ranges, num_cycles=1, sensitivity_steps=0, num_workers=2)
    nominal = outcome(gait, base, 1)
    assert r["nominal"] == nominal and nominal["survived"]
    assert all({k: t[k] for k in nominal} == nominal for t in r["per_trial"])
    assert r["success_rate"] == 1.0 and r["success_ci95"] == list(wilson_interval(3, 3))
    assert r["dx_m"] == {"p10": nominal["dx_m"], "median": nominal["dx_m"], "p90": nominal["dx_m"]}
    assert nominal["speed_m_s"] == pytest.approx(nominal["dx_m"] / nominal["time_s"])
    assert r["sensitivity"] == {}


def test_a_gait_that_falls_nominally_survives_nowhere(zero_ranges):
    # The original gait falls in its second cycle on the 1.7 kg robot with the formula servo.
    base = replace(preset("physical"), servo=FORMULA_SERVO)
    sv = FORMULA_SERVO  # zero-width at its absolute values (scales stay 1)
    at_base = zero_ranges.model_copy(
        update={
            "supply_voltage_v": (sv.supply_voltage_v,) * 2,
            "latency_s": (sv.latency_s,) * 2,
        }
    )
    r = robustness(original_gait(), 4, base, at_base, num_cycles=2, sensitivity_steps=0)
    assert r["nominal"]["survived"] is False
    assert r["success_rate"] == 0.0 and r["success_ci95"] == [0.0, pytest.approx(0.4899, abs=1e-4)]
    assert r["speed_m_s"]["median"] == pytest.approx(r["dx_m"]["median"] / r["nominal"]["time_s"])


def test_results_do_not_depend_on_threads_and_the_sweep_is_one_at_a_time():
    gait, base = original_gait(), preset("vrep")
    ranges = RandomiseConfig(floor_friction=(0.6, 1.0), compliance_slope=(16, 32))
    a = robustness(gait, 3, base, ranges, seed=2, num_cycles=1, sensitivity_steps=2, num_workers=1)
    b = robustness(gait, 3, base, ranges, seed=2, num_cycles=1, sensitivity_steps=2, num_workers=3)
    assert a == b
    s = a["sensitivity"]
    assert s["floor_friction"]["values"] == [0.6, 1.0] and s["compliance_slope"]["values"] == [
        16,
        32,
    ]
    assert s["mass_scale"]["values"] == [0.9, 1.1] and s["mass_scale"]["nominal"] == 1.0
    for entry in s.values():
        assert len(entry["fell"]) == len(entry["values"]) == len(entry["dx_m"])
        assert {"falls_below", "falls_above"} <= set(entry)
    assert a["ranges"]["compliance_slope"] == [16, 32]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"trials": 0}, "`trials` must be 1..10000"),
        ({"seed": -1}, "`seed` must be a non-negative integer"),
        ({"num_cycles": 0}, "`num_cycles` must be a positive integer"),
        ({"num_cycles": 10_000}, "s of simulation; at most"),
        ({"sensitivity_steps": 51}, "`sensitivity_steps` must be 0..50"),
    ],
)
def test_bad_arguments_are_one_line(kwargs, message):
    args = {"trials": 1, **kwargs}
    with pytest.raises(InputError, match=message):
        robustness(original_gait(), args.pop("trials"), preset("vrep"), **args)


def test_cli_json_keys_and_progress(tmp_path, capsys):
    ranges = tmp_path / "r.toml"
    ranges.write_text("[randomise]\nmass_scale = [1.0, 1.0]\ncompliance_slope = [32]\n")
    argv = ["robustness", "original", "--trials", "2", "--cycles", "1", "--ranges", str(ranges)]
    assert main([*argv, "--sensitivity-steps", "1", "--json"]) == 0
    out = capsys.readouterr()
    r = json.loads(out.out)
    for key in ("trials", "success_rate", "success_ci95", "dx_m", "speed_m_s", "ranges"):
        assert key in r
    assert set(r["dx_m"]) == set(r["speed_m_s"]) == {"p10", "median", "p90"}
    assert "sensitivity" in r and r["ranges"]["mass_scale"] == [1.0, 1.0] and r["mass_kg"] == 0.58
    # One line per rollout: nominal, 2 trials, 1 sweep point per parameter.
    assert "robustness: 1/" in out.err and out.err.count("\n") == 1 + 2 + len(PARAMETERS)
    assert main([*argv, "--sensitivity-steps", "0"]) == 0
    assert "survived            2/2 = 100% (95 % CI 34%-100%)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--ranges", "{dir}/missing.toml"], "cannot read ranges file: no such file"),
        (["--ranges", "{dir}/bad.toml"], "bad.toml: mass_scale: lo must not exceed hi"),
        (["--trials", "0"], "Invalid value for '--trials': 0 is outside 1.."),
        (["--cycles", "0"], "Invalid value for '--cycles': 0 is outside 1.."),
        (["--trials", "nan"], "Invalid value for '--trials': 'nan' is not a whole number"),
        (["--workers", "0"], "Invalid value for '--workers': 0 is outside 1..1024"),
        (["--sensitivity-steps", "-1"], "Invalid value for '--sensitivity-steps': -1 is outside"),
        (["--cycles", "100000"], "--cycles 100000 of 11.782 s is"),
        (["--mass", "1", "--preset", "vrep"], "give either --mass or --preset"),
        (["--preset", "nope"], "unknown preset 'nope'"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    (tmp_path / "bad.toml").write_text("mass_scale = [1.2, 1.0]\n")
    argv = ["robustness", "original", *(a.format(dir=tmp_path) for a in args)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("evogait: error: ") and message in err and err.count("\n") == 1
