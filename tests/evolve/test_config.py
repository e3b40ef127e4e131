"""Run configs: domain bounds, strict types, finite floats, safe names, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from evogait.evolve import config as C
from evogait.evolve.config import QUICK, ConfigError, load_config, parse_config
from evogait.evolve.simulate_options import parse_options

EXPERIMENTS = sorted((Path(__file__).parents[2] / "experiments").glob("*.toml"))


def value(cfg, key: str):
    """A field by its flat name ('population_size') or key path ('fitness.abs')."""
    node = cfg
    for part in key.split(".") if "." in key else [*filter(None, [C.SECTION_OF.get(key)]), key]:
        node = getattr(node, part)
    return node


def error(data, source: str = "config", labels=None) -> str:
    with pytest.raises(ConfigError) as info:
        parse_config(data, source, labels)
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.name)
def test_experiments_load_and_round_trip(path: Path) -> None:
    cfg = load_config(path)
    data = json.loads(json.dumps(cfg.model_dump(mode="json"), allow_nan=False))
    assert parse_config(data) == cfg  # what config.json holds parses back


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.name)
def test_experiments_are_written_in_sections(path: Path) -> None:
    import tomllib

    data = tomllib.loads(path.read_text())
    assert not C.is_flat(data) and set(data) <= set(C.RunConfig.model_fields)


def test_quick_and_defaults_round_trip() -> None:
    assert EXPERIMENTS  # the glob found the experiment files
    for cfg in (QUICK, parse_config({})):
        assert parse_config(cfg.model_dump(mode="json")) == cfg


@pytest.mark.parametrize(
    "key, low, high",
    [
        ("population_size", 2, C.MAX_POPULATION_SIZE),
        ("workers", 1, C.MAX_WORKERS),
        ("num_timestamps", 3, C.MAX_NUM_TIMESTAMPS),
        ("num_cycles", 1, C.MAX_CYCLES),
        ("seed", 0, C.MAX_SEED),
        ("moving_speed", 0, 1023),
    ],
)
def test_integer_bounds_are_inclusive(key: str, low: int, high: int) -> None:
    base = {"num_elites": 0, "tournament_size": 1}
    for v in (low, high):
        assert value(parse_config({**base, key: v}), key) == v
    for v in (low - 1, high + 1, 10**400):
        assert error({**base, key: v}).startswith(f"config: {key}: ")


@pytest.mark.parametrize("mass", [C.MIN_MASS_KG, 1.7, C.MAX_MASS_KG])
def test_masses_a_robot_can_have_are_accepted(mass: float) -> None:
    cfg = parse_config({"stages": [{"mass_kg": mass, "generations": 1}]})
    assert cfg.stages[0].mass_kg == mass


@pytest.mark.parametrize("mass", [0.0, 0.0999, 10.01, 1e308, 1e-300, float("inf"), float("nan")])
def test_impossible_masses_name_the_stage(mass: float) -> None:
    data = {"stages": [{"mass_kg": 1.3, "generations": 1}, {"mass_kg": mass, "generations": 1}]}
    assert error(data).startswith("config: stages[1].mass_kg: ")


@pytest.mark.parametrize(
    "key, value",
    [
        ("population_size", "12"),
        ("population_size", 12.5),
        ("population_size", 12.0),
        ("population_size", True),
        ("seed", "0"),
        ("workers", False),
        ("mutation_rate", "0.1"),
        ("mutation_rate", True),
        ("name", 5),
    ],
)
def test_types_are_strict(key: str, value: object) -> None:
    assert error({key: value}).startswith(f"config: {key}: ")


def test_int_where_a_float_belongs_is_accepted() -> None:
    cfg = parse_config({"mutation_sigma": 10, "stages": [{"mass_kg": 1, "generations": 2}]})
    assert cfg.search.mutation_sigma == 10.0 and isinstance(cfg.stages[0].mass_kg, float)


@pytest.mark.parametrize(
    "data, key",
    [
        ({"mutation_sigma": float("inf")}, "mutation_sigma"),
        ({"fitness": {"abs": float("nan")}}, "fitness.abs"),
        ({"fitness": {"fall": 1e300}}, "fitness.fall"),
        ({"init": {"seconds_per_phase": float("inf")}}, "init.seconds_per_phase"),
        ({"init": {"seconds_per_phase": 1e9}}, "init.seconds_per_phase"),
        ({"init": {"seconds_per_phase": 1e-300}}, "init.seconds_per_phase"),
        ({"sim_dt": 1e-300}, "sim_dt"),
        ({"crossover_min_range": 5000.0}, "crossover_min_range"),
        ({"stages": [{"mass_kg": 1.3, "generations": 10**9}]}, "stages[0].generations"),
        ({"stages": [{"mass_kg": 1.3, "generations": 1}] * (C.MAX_STAGES + 1)}, "stages"),
        ({"stages": []}, "stages"),
        ({"init": {"gait": "a\x00b"}}, "init.gait"),
        ({"init": {"gait": "x" * (C.MAX_PATH_CHARS + 1)}}, "init.gait"),
        ({"address": "host:1\x00"}, "address"),
    ],
)
def test_out_of_domain_values_name_the_key(data: dict, key: str) -> None:
    assert error(data).startswith(f"config: {key}: ")


@pytest.mark.parametrize(
    "name", ["../..", "..", ".", "a/b", "/abs", "a\x00b", "", "-flag", "x" * 65, "tab\tname", "é"]
)
def test_unsafe_run_names_are_refused(name: str) -> None:
    assert error({"name": name}).startswith("config: name: ")


@pytest.mark.parametrize("name", ["run", "quick_abs", "a", "exp-1.2+b", "x" * 64])
def test_safe_run_names_are_accepted(name: str) -> None:
    assert parse_config({"name": name}).name == name


def test_labels_name_the_flag_and_values_are_shortened() -> None:
    labels = {"population_size": "--population", "stages[*].generations": "--generations"}
    message = error({"population_size": 2**63}, "command line", labels)
    assert message.startswith("command line: --population: ")
    assert "9223372036854775808" in message
    message = error({"stages": [{"mass_kg": 1, "generations": 0}]}, "command line", labels)
    assert message.startswith("command line: --generations: ")
    assert "<integer of 401 digits>" in error({"seed": 10**400})


def test_options_of_model_and_simulate_share_the_bounds() -> None:
    assert parse_options({"mass_kg": 1.7, "num_cycles": 3}).num_cycles == 3
    with pytest.raises(ConfigError, match=r"^command line: --cycles: "):
        parse_options({"num_cycles": C.MAX_CYCLES + 1}, {"num_cycles": "--cycles"})
    with pytest.raises(ConfigError, match=r"^command line: mass_kg: .*finite"):
        parse_options({"mass_kg": float("nan")})


def load_error(path: Path, content: str | bytes) -> str:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path))
    return message


@pytest.mark.parametrize(
    "name, content, needle",
    [
        ("inf.toml", "[[stages]]\nmass_kg = inf\ngenerations = 1\n", "stages[0].mass_kg"),
        ("nan.toml", "mutation_sigma = nan\n", "mutation_sigma"),
        ("inf.json", '{"mutation_sigma": Infinity}', "mutation_sigma"),
        ("big.json", '{"mutation_sigma": 1e999}', "mutation_sigma"),
        ("str.toml", 'population_size = "12"\n', "population_size"),
        ("int400.toml", "seed = " + "9" * 400 + "\n", "seed"),
        ("int5000.toml", "seed = " + "9" * 5000 + "\n", "4300 digits"),
        ("int5000.json", '{"seed": ' + "9" * 5000 + "}", "4300 digits"),
        ("deep.json", "[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ("deep.toml", "a = " + "[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ("list.json", "[1, 2]", "valid dictionary"),
        ("bad.toml", "population_size = = 3", "not valid TOML"),
        ("bin.toml", b'name = "\xff\xfe"\n', "not UTF-8"),
        ("nul.json", json.dumps({"name": "a\x00b"}), "name"),
        ("up.toml", 'name = "../.."\n', "name"),
    ],
)
def test_bad_config_files_give_one_line(tmp_path: Path, name: str, content, needle: str) -> None:
    assert needle in load_error(tmp_path / name, content)


def test_oversized_and_special_files_are_refused_before_reading(tmp_path: Path) -> None:
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * C.MAX_CONFIG_BYTES + "\n")
    assert "at most" in load_error(big, big.read_text())
    for path in (tmp_path, tmp_path / "missing.toml", Path("/dev/zero")):
        with pytest.raises(ConfigError, match="cannot read config"):
            load_config(path)
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config("a\x00b.toml")


def test_command_line_overrides_go_through_the_config_validation():
    from evogait.evolve.config import with_overrides

    flags = {"population_size": "--population"}
    cfg = with_overrides(QUICK, {"seed": 3, "generations": 2, "workers": None}, flags=flags)
    assert (cfg.seed, [st.generations for st in cfg.stages], cfg.evaluation.workers) == (3, [2], 2)
    with pytest.raises(ConfigError, match=r"^command line: --population: "):
        with_overrides(QUICK, {"population_size": 1}, flags=flags)
    with pytest.raises(ConfigError, match=r"--generations: "):
        with_overrides(QUICK, {"generations": 0})


# --- Sections: the layout config.json and the experiment files use -----------------------

SECTIONED = {
    "name": "tiny",
    "seed": 3,
    "search": {"population_size": 8, "num_elites": 2, "tournament_size": 3, "init": {}},
    "simulation": {"robot": "bioloid-a-long", "num_cycles": 1},
    "fitness": {"abs": 1.0},
    "evaluation": {"workers": 1},
    "stages": [{"mass_kg": 0.58, "generations": 2}],
}


def test_the_flat_layout_reads_as_the_sectioned_one() -> None:
    flat = {
        "name": "tiny",
        "seed": 3,
        "population_size": 8,
        "num_elites": 2,
        "tournament_size": 3,
        "robot": "bioloid-a-long",
        "num_cycles": 1,
        "fitness": {"abs": 1.0},
        "workers": 1,
        "init": {},
        "stages": [{"mass_kg": 0.58, "generations": 2}],
    }
    cfg = parse_config(SECTIONED)
    assert parse_config(flat) == cfg
    # A config.json of that layout ran on the formula servo (before simulation.servo).
    assert C.migrate_config(flat) == {k: v for k, v in SECTIONED.items()} | {
        "search": {
            **SECTIONED["search"],
            **{k: C.ADDED_FIELDS[k] for k in ("strategy", "representation")},
            "cmaes": C.CMAESConfig().model_dump(mode="json"),  # before CMA-ES
            # before the period gene: its fixed period, the speed cap of its code
            "period": {  # before the period gene: its code's cap, no wait margin
                **C.PeriodConfig().model_dump(mode="json"),
                "speed_cap": C.OLD_SPEED_CAP,
                "whole_ms_waits": False,
            },
            "oscillator": C.OscillatorConfig().model_dump(mode="json"),
            "nsga2": C.NSGA2Config().model_dump(mode="json"),  # before NSGA-II
            "repertoire": C.RepertoireConfig().model_dump(mode="json"),  # before QD
            "keep_start": False,  # before keep_start: the start gait never scored
        },
        "simulation": {
            **SECTIONED["simulation"],
            "servo": "formula",
            "model": {"servo": {}, "body": {}},  # before robot files: the plain robot
            "duration_s": None,  # before timed scenarios: its cycles
        },
        # before the heading weight, the walk check and the direction
        "fitness": {**SECTIONED["fitness"], "heading": 0.0, "walk": 0.0, "direction": "forward"},
        "evaluation": {**SECTIONED["evaluation"], "device": None},  # before the warp backend
    } | {name: section().model_dump(mode="json") for name, section in C.OFF_SECTIONS.items()} | {
        "balance": C.OFF_BALANCE.model_dump(mode="json"),  # before the gyro: balance off
        "logging": C.OFF_LOGGING.model_dump(mode="json"),  # before [logging]: jsonl only
    }
    assert parse_config(C.migrate_config(flat)).simulation.servo == "formula"
    assert cfg.simulation.servo == "measured"  # a config file without it: the measured servo
    assert cfg.search.keep_start  # likewise: a new config scores its start gait
    dumped = cfg.model_dump(mode="json")
    assert set(dumped) == {
        "name",
        "seed",
        "search",
        "simulation",
        "fitness",
        "evaluation",
        "robust",
        "randomise",
        "balance",
        "logging",
        "stages",
    }
    assert parse_config(dumped) == cfg and C.missing_fields(dumped) == []


@pytest.mark.parametrize(
    "data, key",
    [
        ({"search": {"population_size": 1}}, "search.population_size"),
        ({"search": {"init": {"gait": "a\x00b"}}}, "search.init.gait"),
        ({"simulation": {"robot": "bioloid-b"}}, "simulation.robot"),
        ({"simulation": {"sim_dt": 0.003}}, "simulation.sim_dt"),
        ({"simulation": {"num_cycles": C.MAX_CYCLES + 1}}, "simulation.num_cycles"),
        ({"evaluation": {"workers": C.MAX_WORKERS + 1}}, "evaluation.workers"),
        ({"evaluation": {"backend": "mpi"}}, "evaluation.backend"),
        ({"search": {"generations": 3}}, "search.generations"),
        ({"search": 5}, "search"),
        ({"stages": [{"mass_kg": 10.5, "generations": 1}]}, "stages[0].mass_kg"),
    ],
)
def test_sectioned_errors_name_the_key_path(data: dict, key: str) -> None:
    assert error(data).startswith(f"config: {key}: ")


def test_flat_errors_name_the_key_as_written() -> None:
    assert error({"sim_dt": 0.003}).startswith("config: sim_dt: must divide 0.02 s")
    assert error({"init": {"gait": ""}}).startswith("config: init.gait: ")
    assert error({"robot": "x"}).startswith("config: robot: ")
    message = error({"population_size": 4, "search": {"population_size": 5}})
    assert message == "config: population_size: given both at the top level and in [search]"


def test_cross_field_errors_name_the_section() -> None:
    message = error({"search": {"population_size": 4, "num_elites": 4}})
    assert message == "config: search: num_elites (4) must be smaller than population_size (4)"


def test_overrides_find_each_field_in_its_section() -> None:
    cfg = with_overrides_(
        QUICK,
        {"robot": "bioloid-a-long", "workers": 3, "population_size": 30, "fitness.abs": 2.0},
    )
    assert cfg.simulation.robot == "bioloid-a-long" and cfg.evaluation.workers == 3
    assert (cfg.search.population_size, cfg.fitness.abs) == (30, 2.0)
    with pytest.raises(ConfigError, match=r"^command line: --robot: Input should be"):
        with_overrides_(QUICK, {"robot": "bioloid-b"})
    with pytest.raises(ConfigError, match=r"^command line: --sim-dt: must divide"):
        with_overrides_(QUICK, {"sim_dt": 0.003})
    for key in ("nonsense", "search.nonsense", "search.init.gait.x"):
        with pytest.raises(ValueError, match="not a config field"):
            with_overrides_(QUICK, {key: 1})


def with_overrides_(cfg, overrides):
    return C.with_overrides(cfg, overrides)


def test_one_mass_check_for_configs_flags_and_robot_params() -> None:
    from evogait.robot.params import RobotParams, check_mass_kg, with_mass

    for mass in (0.0999, 10.01):
        config_msg = error({"stages": [{"mass_kg": mass, "generations": 1}]})
        with pytest.raises(ConfigError) as flag:
            parse_options({"mass_kg": mass}, {"mass_kg": "--mass"})
        with pytest.raises(ValueError) as params:
            with_mass(RobotParams(), mass)
        with pytest.raises(ValueError) as check:
            check_mass_kg(mass)
        assert str(check.value) in config_msg and str(check.value) in str(flag.value)
        assert str(params.value) == f"{check.value}, got {mass}"
    assert with_mass(RobotParams(), 1).mass_kg == 1.0


def test_missing_fields_are_key_paths_of_what_changes_results() -> None:
    data = parse_config(SECTIONED).model_dump(mode="json")
    del data["simulation"]["sim_dt"], data["search"]["init"]["gait"], data["evaluation"]
    assert C.missing_fields(data) == ["search.init.gait", "simulation.sim_dt"]
