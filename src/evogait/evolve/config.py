"""Run configuration of an evolution: validated, frozen, written to ``config.json``.

A config has top-level ``name`` and ``seed`` and the sections ``[search]``
(``search_config.SearchConfig``, with ``[search.init]`` and the other subtables;
``[search.repertoire]`` in ``repertoire_config``), ``[simulation]``
(``sim.config.SimulationConfig``), ``[fitness]`` (``fitness.FitnessConfig``),
``[evaluation]`` (``evaluate.config.EvaluationConfig``, never changes a result),
``[robust]`` (``robust.aggregate.RobustConfig``: fitness over K random physics variants;
off when absent), ``[randomise]`` (``robust.config.RandomiseConfig``: the variants'
ranges), ``[balance]`` (``balance_config.RunBalanceConfig``: the gyro balance law every
rollout plays, ``balance.config.BalanceConfig``, plus ``evolve`` and ``gain_max``: its
gains as genes; off when absent), ``[logging]`` (``logging_config.LoggingConfig``:
TensorBoard events beside ``metrics.jsonl``; never changes a result) and ``[[stages]]``
(``stages_config.StageConfig``); their shared bounds are in ``config_bounds``. Config
files (TOML or JSON) and command-line flags are validated by one path, ``parse_config``
(``with_overrides`` for flags); unknown keys, wrong types and impossible values are
rejected with one line naming the key (or the flag; ``config_validation``). The flat
layout of evogait <= 0.2 (every field at the top level) is still read:
``migrate_config`` moves each field into its section. The thesis' defaults (chapter 4):
population 100, 1000 generations, the best 10 kept, tournaments of 10, constrained
uniform crossover, constrained mutation at a 5 % per-gene rate.

Example:
  >>> cfg = parse_config({"search": {"population_size": 24}, "simulation": {"num_cycles": 2}})
  >>> cfg.search.population_size, cfg.simulation.robot
  (24, 'bioloid-a')
  >>> parse_config({"population_size": 24}).search.population_size  # the flat layout
  24
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, model_validator

from evogait.balance.law import GAIN_NAMES
from evogait.evaluate.config import MAX_WORKERS, EvaluationConfig  # noqa: F401 (re-exported)
from evogait.evolve.balance_config import RunBalanceConfig
from evogait.evolve.config_bounds import (  # noqa: F401 (re-exported: the bounds a file is checked by)
    MAX_CONFIG_BYTES,
    MAX_GENERATIONS,
    MAX_NUM_TIMESTAMPS,
    MAX_PATH_CHARS,
    MAX_POPULATION_SIZE,
    MAX_SEED,
    MAX_STAGES,
    RunName,
)
from evogait.evolve.config_validation import ConfigError, validate_section  # noqa: F401
from evogait.evolve.logging_config import LoggingConfig
from evogait.evolve.objectives import ROBUST_ONLY
from evogait.evolve.repertoire_config import RepertoireConfig
from evogait.evolve.search_config import (
    CMAESConfig,
    NSGA2Config,
    OscillatorConfig,
    PeriodConfig,
    SearchConfig,
)
from evogait.evolve.stages_config import StageConfig
from evogait.fitness import MAX_WEIGHT, FitnessConfig  # noqa: F401 (re-exported)
from evogait.robot import DEFAULT_ROBOT
from evogait.robot.file import RobotModel
from evogait.robot.params import MAX_MASS_KG, MIN_MASS_KG, MassKg  # noqa: F401 (re-exported)
from evogait.robust.aggregate import RobustConfig
from evogait.robust.config import ADDED_RANGES, RandomiseConfig
from evogait.section import Section
from evogait.sim.config import (  # noqa: F401 (re-exported)
    MAX_CYCLES,
    MAX_SIMULATED_S,
    MIN_SIM_DT,
    DurationS,
    MovingSpeed,
    NumCycles,
    SimulationConfig,
)
from evogait.userfile import load_document


class RunConfig(Section):
    """Everything that decides an evolution run; the seed is its only randomness."""

    name: RunName = "run"
    """Label of the run, also its folder name runs/<name>-<time>."""
    seed: int = Field(0, ge=0, le=MAX_SEED)
    """Root seed: generation g of stage s draws from default_rng([seed, s, g])."""
    search: SearchConfig = SearchConfig()
    simulation: SimulationConfig = SimulationConfig()
    fitness: FitnessConfig = FitnessConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
    robust: RobustConfig = RobustConfig()
    randomise: RandomiseConfig = RandomiseConfig()
    balance: RunBalanceConfig = RunBalanceConfig()
    logging: LoggingConfig = LoggingConfig()
    # Not strict: a list (JSON, TOML) is the normal form of the tuple.
    stages: tuple[StageConfig, ...] = Field(
        (StageConfig(mass_kg=0.58, generations=1000),),
        min_length=1,
        max_length=MAX_STAGES,
        strict=False,
    )
    """Weight curriculum, e.g. 0.58 -> 1.3 -> 1.5 -> 1.7 kg."""

    @model_validator(mode="after")
    def _check(self) -> RunConfig:
        self._check_balance()
        if self.fitness.walk and self.evaluation.backend == "warp":
            raise ValueError(
                "fitness.walk: the walk check is measured at every physics step, which the "
                "warp backend does not record; use threads, processes or ray"
            )
        robust_only = [o for o in self.search.nsga2.objectives if o in ROBUST_ONLY]
        if self.search.strategy == "nsga2" and robust_only and not self.robust.trials:
            raise ValueError(
                f"search.nsga2.objectives: {robust_only[0]!r} needs robust evaluation "
                "(robust.trials > 0)"
            )
        if self.robust.trials:
            # Every variant of every stage must be a robot that can exist.
            lo, hi = self.randomise.mass_scale
            for st in self.stages:
                for scale in (lo, hi):
                    if not MIN_MASS_KG <= st.mass_kg * scale <= MAX_MASS_KG:
                        raise ValueError(
                            f"randomise.mass_scale {scale:g} of the {st.mass_kg:g} kg stage "
                            f"gives {st.mass_kg * scale:.6g} kg; robots weigh "
                            f"{MIN_MASS_KG:g}..{MAX_MASS_KG:g} kg"
                        )
        return self

    def _check_balance(self) -> None:
        bal, search = self.balance, self.search
        tunes = search.representation == "gains"  # plays balance whatever `enabled` says
        if bal.evolve and not bal.enabled:
            raise ValueError("balance.evolve needs balance.enabled = true")
        if bal.evolve and tunes:
            raise ValueError(
                "balance.evolve: representation 'gains' evolves the gains already; leave it off"
            )
        if tunes and search.period.evolve:
            raise ValueError("search.period.evolve: representation 'gains' plays a fixed gait")
        if not (bal.enabled or tunes):
            return
        if self.simulation.servo != "measured":
            raise ValueError(
                "balance.enabled needs simulation.servo 'measured' (a controller with a "
                "control period)"
            )
        if self.evaluation.backend == "warp":
            raise ValueError(
                "balance.enabled: the warp backend plays open loop only; use threads, "
                "processes or ray"
            )
        if bal.evolve or tunes:
            for name, g in zip(GAIN_NAMES, bal.gains(), strict=True):
                if not 0 <= g <= bal.gain_max:
                    raise ValueError(
                        f"balance.{name} {g:g} is outside the evolved range "
                        f"0..{bal.gain_max:g} (balance.gain_max)"
                    )


SECTIONS: dict[str, type[Section]] = {
    "search": SearchConfig,
    "simulation": SimulationConfig,
    "evaluation": EvaluationConfig,
}
"""Sections whose fields the flat layout held at the top level."""
SECTION_OF: dict[str, str] = {key: name for name, m in SECTIONS.items() for key in m.model_fields}
"""Flat field name -> its section, e.g. 'population_size' -> 'search'."""
EXECUTION_SECTION = "evaluation"
"""The section that decides where a run is evaluated, never its result."""
ADDED_FIELDS: dict[str, Any] = {
    "strategy": "thesis_ga",
    "representation": "matrix",
    "robot": DEFAULT_ROBOT,
}
"""Fields added after evogait 0.2's flat config.json layout, with the value its runs used."""
OLD_SERVO = "formula"
"""The servo model of run directories written before ``simulation.servo`` existed."""
OLD_KEEP_START = False
"""``search.keep_start`` of run directories written before it existed: the thesis GA,
which never evaluated its start gait."""
OLD_SPEED_CAP = 300
"""``search.period.speed_cap`` of run directories written before ``[search.period]``: the
default speed cap of their code (``transfer.calibration.DEFAULT_SPEED_CAP`` was 300). They
never evolved the period, so it decides nothing; pinned so that their config reads as they
ran, whatever today's default. (A ``[search.period]`` without ``speed_cap`` is refused by
``missing_fields``.)"""
OFF_SECTIONS: dict[str, type[Section]] = {"robust": RobustConfig, "randomise": RandomiseConfig}
"""Sections added after runs were written without them: robust evaluation and its ranges,
off (trials 0) when absent, as those runs were."""
OFF_BALANCE = RunBalanceConfig()
"""``[balance]`` of runs written before the gyro: off, as those runs played (and its
gains not evolved: ``evolve`` and ``gain_max`` came later, added to a ``[balance]``
written without them)."""
OFF_LOGGING = LoggingConfig()
"""``[logging]`` of runs written before it: ``metrics.jsonl`` only, as those runs logged."""


def is_flat(data: Any) -> bool:
    """Whether a config mapping holds section fields at the top level (evogait <= 0.2)."""
    return isinstance(data, Mapping) and any(key in SECTION_OF for key in data)


def _sectioned(data: Any, source: str) -> tuple[Any, dict[str, str]]:
    """A config mapping with each top-level section field moved into its section.

    Returns:
      (the mapping, {new key path: key as written}) so that errors name the key the
      file holds. A field given both at the top level and in its section is an error.
    """
    if not is_flat(data):
        return data, {}
    out = {k: v for k, v in data.items() if k not in SECTION_OF}
    labels = {}
    for key, value in data.items():
        section = SECTION_OF.get(key)
        if section is None:
            continue
        held = out.get(section, {})
        if not isinstance(held, Mapping):
            out[key] = value  # validation names the section that is not a table
            continue
        if key in held:
            raise ConfigError(f"{source}: {key}: given both at the top level and in [{section}]")
        out[section] = {**held, key: value}
        labels[f"{section}.{key}"] = key
    return out, labels


def migrate_config(data: Mapping[str, Any]) -> dict[str, Any]:
    """A config.json mapping in today's sectioned layout.

    The flat layout of evogait <= 0.2 gets what it left implicit, with the value its runs
    used (``ADDED_FIELDS``), and each field moved into its section. Either layout
    without ``robust`` gets it switched off (``OFF_SECTIONS``, what such runs did), and
    then the default ``randomise`` ranges, which decide nothing when it is off; a
    robust run without its ranges stays without them (``missing_fields`` names them).
    A ``[simulation]`` without ``model`` (before robot files) gets it empty: the plain
    robot, which is what such runs simulated, and without ``duration_s`` plays its
    cycles. A thesis-GA ``[search]`` without ``cmaes``
    (before CMA-ES) gets its defaults, which that strategy never reads; likewise any
    other strategy's ``[search]`` without ``nsga2`` (before NSGA-II) or ``repertoire``
    (before the repertoire), and an oscillator without ``drive`` drives no more servos
    than its start gait's. One without
    ``period`` (before the period gene) gets a fixed period, the speed cap of its code
    (``OLD_SPEED_CAP``) and the oscillator defaults, and a ``period`` without
    ``whole_ms_waits`` keeps the bound it searched under (off),
    which a matrix run never reads; one without ``keep_start`` never evaluated its start
    gait (``OLD_KEEP_START``). A ``[fitness]`` without ``heading`` or ``walk`` weighs them 0,
    and one without ``direction`` rewards walking forward; an
    ``[evaluation]`` without ``device`` (before the warp backend) gets none, and a
    config without ``balance`` (before the gyro) gets it off (``OFF_BALANCE``), and one
    without ``logging`` logs to ``metrics.jsonl`` only (``OFF_LOGGING``).
    The run's digest stays that of the file as written (``rundir.config_sha256`` of the
    raw mapping).
    """
    out = _sectioned({**ADDED_FIELDS, **data}, "config.json")[0] if is_flat(data) else dict(data)
    sim = out.get("simulation")
    if isinstance(sim, Mapping) and "servo" not in sim:
        out["simulation"] = sim = {**sim, "servo": OLD_SERVO}
    if isinstance(sim, Mapping) and "model" not in sim:
        # Runs before robot files simulated the plain robot: no overrides.
        out["simulation"] = sim = {**sim, "model": RobotModel().model_dump(mode="json")}
    if isinstance(sim, Mapping) and "duration_s" not in sim:
        # Runs before timed scenarios played their cycles.
        out["simulation"] = {**sim, "duration_s": None}
    search = out.get("search")
    if isinstance(search, Mapping) and "cmaes" not in search and search.get("strategy") != "cmaes":
        # Runs before CMA-ES: [search.cmaes] decides nothing for the thesis GA.
        out["search"] = search = {**search, "cmaes": CMAESConfig().model_dump(mode="json")}
    if isinstance(search, Mapping) and "period" not in search:
        # Runs before the period gene played their start gait's period (at the speed cap of
        # their code); they were all matrix runs, which never read [search.oscillator].
        out["search"] = search = {
            **search,
            "period": {
                **PeriodConfig().model_dump(mode="json"),
                "speed_cap": OLD_SPEED_CAP,
                "whole_ms_waits": False,
            },
            "oscillator": OscillatorConfig().model_dump(mode="json"),
        }
    if isinstance(search, Mapping) and "nsga2" not in search and search.get("strategy") != "nsga2":
        # Runs before NSGA-II: [search.nsga2] decides nothing for the other strategies.
        out["search"] = search = {**search, "nsga2": NSGA2Config().model_dump(mode="json")}
    if (
        isinstance(search, Mapping)
        and "repertoire" not in search
        and search.get("strategy") != "repertoire"
    ):
        # Runs before the repertoire: [search.repertoire] decides nothing for the others.
        out["search"] = search = {
            **search,
            "repertoire": RepertoireConfig().model_dump(mode="json"),
        }
    period = search.get("period") if isinstance(search, Mapping) else None
    if isinstance(period, Mapping) and "whole_ms_waits" not in period:
        # Runs before it bounded the period gene by one tick per step only.
        out["search"] = search = {**search, "period": {**period, "whole_ms_waits": False}}
    osc = search.get("oscillator") if isinstance(search, Mapping) else None
    if isinstance(osc, Mapping) and "drive" not in osc:
        # Runs before `drive` drove their start gait's servos only.
        out["search"] = search = {**search, "oscillator": {**osc, "drive": []}}
    if isinstance(search, Mapping) and "keep_start" not in search:
        # Runs before keep_start never evaluated their start gait.
        out["search"] = {**search, "keep_start": OLD_KEEP_START}
    fit = out.get("fitness")
    if isinstance(fit, Mapping) and "heading" not in fit:
        # Runs before the heading weight did not weigh the heading.
        out["fitness"] = fit = {**fit, "heading": 0.0}
    if isinstance(fit, Mapping) and "walk" not in fit:
        # Runs before the walk check did not weigh it.
        out["fitness"] = fit = {**fit, "walk": 0.0}
    if isinstance(fit, Mapping) and "direction" not in fit:
        # Runs before the direction rewarded walking forward.
        out["fitness"] = {**fit, "direction": "forward"}
    ranges = out.get("randomise")
    if isinstance(ranges, Mapping):
        out["randomise"] = {**{k: list(v) for k, v in ADDED_RANGES.items()}, **ranges}
    ev = out.get("evaluation")
    if isinstance(ev, Mapping) and "device" not in ev:
        # Runs before the warp backend ran on the CPU: no Warp device.
        out["evaluation"] = {**ev, "device": None}
    off = OFF_BALANCE.model_dump(mode="json")
    bal = out.get("balance")
    if bal is None:
        out["balance"] = off
    elif isinstance(bal, Mapping):
        out["balance"] = {"evolve": off["evolve"], "gain_max": off["gain_max"], **bal}
    if "logging" not in out:
        out["logging"] = OFF_LOGGING.model_dump(mode="json")
    if "robust" not in out:
        out["robust"] = OFF_SECTIONS["robust"]().model_dump(mode="json")
        if "randomise" not in out:
            out["randomise"] = OFF_SECTIONS["randomise"]().model_dump(mode="json")
    return out


def _submodel(model: type[BaseModel], key: str) -> type[BaseModel] | None:
    """The model of a field that is a section (or init), else None."""
    sub = model.model_fields[key].annotation
    return sub if isinstance(sub, type) and issubclass(sub, BaseModel) else None


def missing_fields(data: Mapping[str, Any]) -> list[str]:
    """Key paths of result-deciding fields a sectioned config mapping lacks.

    Every field but the ``evaluation`` section's (where a run is evaluated never changes
    its result); e.g. ['simulation.sim_dt'] for a config.json written before sim_dt.
    The ``randomise`` ranges count only when ``robust.trials`` is not 0.
    """
    robust = data.get("robust")
    robust_on = not isinstance(robust, Mapping) or robust.get("trials", 0) != 0

    def walk(model: type[BaseModel], node: Mapping[str, Any], prefix: str) -> list[str]:
        out = []
        for key in model.model_fields:
            sub = _submodel(model, key)
            if sub is EvaluationConfig or (sub is RandomiseConfig and not robust_on):
                continue
            if key not in node:
                out.append(prefix + key)
            elif sub is not None and isinstance(node[key], Mapping):
                out += walk(sub, node[key], f"{prefix}{key}.")
        return out

    return walk(RunConfig, data, "")


def parse_config(
    data: Any, source: str = "config", labels: Mapping[str, str] | None = None
) -> RunConfig:
    """Validate a config mapping (sectioned, or flat as evogait <= 0.2 wrote it).

    Args:
      data: the config as plain data (parsed TOML/JSON, or model_dump output).
      source: what to call the config in messages (a file name, "command line").
      labels: names to show instead of key paths, e.g.
        {"search.population_size": "--population"}; list indices are written [*].

    Returns:
      The validated, frozen RunConfig; ConfigError with one line naming the key (as
      the mapping spells it) if it is invalid.
    """
    labels = labels or {}
    data, moved = _sectioned(data, source)
    # A moved key is named as written, or by the label given for that spelling.
    names = {path: labels.get(written, written) for path, written in moved.items()}
    return validate_section(RunConfig, data, source, {**names, **labels})


def _path(key: str) -> list[str]:
    """Key path of a config field: 'population_size' -> ['search', 'population_size']."""
    parts = key.split(".") if "." in key else [*filter(None, [SECTION_OF.get(key)]), key]
    model: type[BaseModel] | None = RunConfig
    for part in parts:
        if model is None or part not in model.model_fields:
            raise ValueError(f"not a config field: {key!r}")
        model = _submodel(model, part)
    return parts


def with_overrides(
    cfg: RunConfig,
    overrides: Mapping[str, Any],
    source: str = "command line",
    flags: Mapping[str, str] | None = None,
) -> RunConfig:
    """``cfg`` with command-line values, through the same validation as a config file.

    Args:
      cfg: the config the flags change (a file's, or QUICK).
      overrides: field name (e.g. 'population_size', found in its section) or key path
        ('fitness.abs'), or 'generations' (every stage's) -> value; None means the flag
        was not given.
      source: what to call the config in messages.
      flags: how a key's flag is spelt when it is not '--' + its field name in
        kebab-case, e.g. {"population_size": "--population"}; errors name the flag.

    Returns:
      The validated RunConfig; ConfigError (one line naming the flag) if it is invalid.
    """
    data = cfg.model_dump(mode="json")
    labels = {}
    for key, value in overrides.items():
        if value is None:
            continue
        flag = (flags or {}).get(key, "--" + key.rsplit(".", 1)[-1].replace("_", "-"))
        if key == "generations":
            data["stages"] = [{**st, "generations": value} for st in data["stages"]]
            labels["stages[*].generations"] = flag
            continue
        *parents, leaf = _path(key)
        node = data
        for part in parents:
            node = node[part]
        node[leaf] = value
        labels[".".join([*parents, leaf])] = flag
    return parse_config(data, source, labels)


def load_config(path: str | Path) -> RunConfig:
    """Read a TOML (or, for a .json name, JSON) config file of at most MAX_CONFIG_BYTES.

    Raises ConfigError with one line for a missing, unreadable, oversized, non-UTF-8,
    malformed or invalid file.
    """
    p = Path(path)
    data = load_document(p, "config", MAX_CONFIG_BYTES, ConfigError)  # the one bounded reader
    return parse_config(data, str(p))


# The README's main job: a short evolution on the light model that finishes in minutes
# on a 2-core laptop and beats the original gait.
QUICK = RunConfig(
    name="quick",
    search=SearchConfig(population_size=24, num_elites=3, tournament_size=4),
    fitness=FitnessConfig(abs=0.0),
    stages=(StageConfig(mass_kg=0.58, generations=20),),
)
