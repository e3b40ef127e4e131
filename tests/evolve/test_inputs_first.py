"""Every file a run's config names is read and checked before the run directory exists:
a missing, FIFO, folder, malformed or inconsistent start gait, repertoire seed or earlier
population is refused by ``evogait evolve`` with one stderr line and exit 2, for every
strategy, and nothing is made (no folder, no ``run directory:`` line)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from evogait.cli import main
from evogait.evolve.config import parse_config
from evogait.evolve.runner import create_run, run_evolution

STAGES = [{"mass_kg": 0.58, "generations": 1}]
SEARCH = {
    "thesis_ga": {"num_elites": 2, "tournament_size": 3},
    "cmaes": {},
    "nsga2": {},
    "repertoire": {
        "repertoire": {
            "num_emitters": 2,
            "cells": [4, 3],
            "forward_speed": [-0.02, 0.02],
            "turn_rate": [-3.0, 3.0],
            "sigma0": 0.01,
        },
    },  # fmt: skip
}


def config(strategy: str, init: dict | None = None, seeds: list | None = None) -> dict:
    search = {"strategy": strategy, "population_size": 6,
              "init": {"seconds_per_phase": 0.3, **(init or {})},
              **json.loads(json.dumps(SEARCH[strategy]))}  # fmt: skip
    if seeds is not None:
        search["repertoire"]["seeds"] = seeds
    return {"name": "t", "search": search, "simulation": {"num_cycles": 1}, "stages": STAGES}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, str]:
    """Bad files of every kind, and earlier runs to take a population from."""
    d = tmp_path_factory.mktemp("named")
    os.mkfifo(d / "fifo.json")
    (d / "folder.json").mkdir()
    (d / "malformed.json").write_text('{"gait": ')
    (d / "notarun").mkdir()
    (d / "corrupt").mkdir()
    (d / "corrupt" / "config.json").write_text("{not json")
    (d / "corrupt" / "metrics.jsonl").write_text("")
    turning = {**config("thesis_ga", {"gait": "turn-left"}), "name": "turning"}
    run_evolution(create_run(parse_config(turning), d / "turning"))  # 14 servos
    return {
        "missing": str(d / "missing.json"),
        "fifo": str(d / "fifo.json"),
        "folder": str(d / "folder.json"),
        "malformed": str(d / "malformed.json"),
        "pop missing": str(d / "norun"),
        "pop fifo": str(d / "fifo.json"),
        "pop folder": str(d / "notarun"),
        "pop malformed": str(d / "corrupt"),
        "pop servos": str(d / "turning"),  # its genomes drive 4 servos more
    }


def cases() -> list[tuple[str, str]]:
    out = []
    for strategy in SEARCH:
        out += [(strategy, f"gait {k}") for k in ("missing", "fifo", "folder", "malformed")]
        out += [(strategy, f"pop {k}") for k in ("missing", "fifo", "folder", "malformed",
                                                  "servos")]  # fmt: skip
    for rep in ("matrix", "oscillator"):
        out += [(f"repertoire {rep}", f"seed {k}")
                for k in ("missing", "fifo", "folder", "malformed", "servos")]  # fmt: skip
    return out


def bad_config(strategy: str, kind: str, files: dict[str, str]) -> dict:
    what, _, name = kind.partition(" ")
    if what == "gait":
        return config(strategy, {"gait": files[name]})
    if what == "pop":
        return config(strategy, {"source": "population", "population": files[kind]})
    representation = strategy.split()[1]
    seed = "turn-left" if name == "servos" else files[name]  # drives 1, 2, 7, 8 besides
    cfg = config("repertoire", seeds=["fast", seed])
    cfg["search"]["representation"] = representation
    return cfg


@pytest.mark.parametrize(("strategy", "kind"), cases())
def test_a_bad_named_file_is_refused_before_the_run_directory(
    strategy, kind, files, tmp_path, capsys
):
    path = tmp_path / "c.json"
    path.write_text(json.dumps(bad_config(strategy, kind, files)))
    runs = tmp_path / "runs"
    runs.mkdir()
    capsys.readouterr()
    code = main(["evolve", str(path), "--out", str(runs / "r")])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    assert "Traceback" not in err and "run directory:" not in out + err
    assert os.listdir(runs) == []  # not even a hidden folder of a creation


def test_good_seeds_and_population_still_run(files, tmp_path):
    cfg = config("repertoire", seeds=["fast", "ready"])  # the start gait's servos
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg))
    assert main(["evolve", str(path), "--out", str(tmp_path / "qd")]) == 0
    same = config("thesis_ga", {"source": "population", "population": files["pop servos"],
                                "gait": "turn-left"})  # fmt: skip
    path.write_text(json.dumps(same))
    assert main(["evolve", str(path), "--out", str(tmp_path / "ga")]) == 0
    assert Path(tmp_path / "ga" / "best.json").is_file()
