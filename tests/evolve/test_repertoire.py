"""The repertoire (pyribs quality diversity): the archive holds exactly what evogait
measured, a killed run resumes to the same bits, and a bad [search.repertoire] is one line."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from forge import cli, read_members, rewrite
from tiny_run import assert_same_run, interrupt_after_generation_1

from evogait.evolve.checkpoint import list_checkpoints, load_checkpoint
from evogait.evolve.config import parse_config
from evogait.evolve.repertoire import FAILED, Repertoire, power_of, results_of, survival_of
from evogait.evolve.runner import create_run, run_evolution

QD = {
    "name": "qd",
    "seed": 5,
    "search": {
        "strategy": "repertoire",
        "representation": "oscillator",
        "population_size": 6,
        "init": {"seconds_per_phase": 0.3},
        "oscillator": {"symmetric": False, "drive": [7, 8]},
        "repertoire": {
            "num_emitters": 2,
            "cells": [4, 3],
            "forward_speed": [-0.02, 0.02],
            "turn_rate": [-3.0, 3.0],
            "sigma0": 0.01,
        },
    },
    "simulation": {"duration_s": 1.0},
    "stages": [{"mass_kg": 0.58, "generations": 3}],
}


def cfg_with(**search):
    data = json.loads(json.dumps(QD))
    data["search"]["repertoire"].update(search)
    return parse_config(data)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    run = create_run(cfg_with(), tmp_path_factory.mktemp("qd") / "run")
    run_evolution(run)
    return run


def _metrics(fell=False, energy=2.0, time_s=1.0, fwd=0.01, turn=1.0, **kw):
    return {"fell": fell, "unstable": False, "energy_j": energy, "sim_time_s": time_s,
            "time_to_fall_s": 0.5 if fell else None, "forward_speed_m_s": fwd,
            "turn_rate_deg_s": turn, **kw}  # fmt: skip


def test_objective_survival_power_and_descriptors_by_hand():
    rep = cfg_with(power_scale_w=4.0, min_survival=0.75).search.repertoire
    ms = [
        _metrics(),  # stands, 2 J in 1 s: 2 W -> 1 / (1 + 2/4)
        _metrics(fell=True),  # fell: fails its cell
        _metrics(fall_rate=0.25, energy=6.0, time_s=2.0, fwd=-0.1, turn=-7.5),  # 3/4 stood
        _metrics(fall_rate=0.5),  # 1/2 < min_survival
        _metrics(fwd=None),  # a descriptor missing
        _metrics(unstable=True),
    ]
    told = results_of(ms, rep)
    assert told.shape == (6, 5)
    np.testing.assert_array_equal(told[0], [1 / 1.5, 1.0, 2.0, 0.01, 1.0])
    np.testing.assert_array_equal(told[2], [0.75 / (1 + 3.0 / 4.0), 0.75, 3.0, -0.1, -7.5])
    assert told[1, 0] == told[3, 0] == told[4, 0] == told[5, 0] == FAILED
    assert told[4, 3] == 0.0  # a missing descriptor is told as 0 (and never enters)
    assert survival_of(ms[1]) == 0.0 and survival_of(ms[3]) == 0.5
    assert power_of(ms[1]) == 2.0 / 0.5  # energy over the time walked, up to the fall
    assert math.isinf(power_of({"energy_j": None}))


def _cell(measures, rep):
    """Grid index of descriptors, by hand: floor of the position in each range, clipped."""
    idx = []
    for value, (lo, hi), n in zip(measures, rep.ranges(), rep.cells, strict=True):
        idx.append(min(n - 1, max(0, math.floor((value - lo) / (hi - lo) * n))))
    return int(np.ravel_multi_index(idx, rep.cells))


def test_the_archive_holds_exactly_what_was_measured(finished):
    cfg = cfg_with()
    rep = cfg.search.repertoire
    states = [load_checkpoint(p) for p in list_checkpoints(finished)]
    assert [s["generation"] for s in states] == [0, 1, 2]
    last = states[-1]["strategy_state"]
    history = last["history"]
    assert history.shape == (3, 6, 5)
    for g, state in enumerate(states):
        # what pyribs was told of generation g is what the metrics of generation g give
        np.testing.assert_array_equal(history[g], results_of(state["metrics"], rep))
        np.testing.assert_array_equal(state["fitness"], history[g][:, 0])
    # each filled cell: the first best of the rows told in it that stood (threshold 0)
    best: dict[int, tuple[float, int, int]] = {}
    for g in range(3):
        for i, row in enumerate(history[g]):
            if row[0] > 0:
                c = _cell(row[3:], rep)
                if c not in best or row[0] > best[c][0]:
                    best[c] = (row[0], g, i)
    assert last["cells"].tolist() == sorted(best)
    assert len(best) >= 2, "the tiny run should fill more than one cell"
    genomes = [s["population"] for s in states]
    for k, c in enumerate(last["cells"]):
        objective, g, i = best[int(c)]
        assert last["objective"][k] == objective and last["found"][k] == g
        np.testing.assert_array_equal(last["measures"][k], history[g][i, 3:])
        assert last["survival"][k] == history[g][i, 1] and last["power_w"][k] == history[g][i, 2]
        np.testing.assert_array_equal(last["elites"][k], genomes[g][i].ravel())
    rows = [json.loads(x) for x in (finished / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["cells_filled"] == len(best)
    assert rows[-1]["coverage"] == len(best) / 12
    assert rows[-1]["qd_score"] == float(last["objective"].sum())


def test_killed_and_resumed_on_processes_is_the_uninterrupted_run(finished, tmp_path, monkeypatch):
    run = create_run(cfg_with(), tmp_path / "cut")
    interrupt_after_generation_1(run)
    replays = []
    replay = Repertoire.replay
    monkeypatch.setattr(
        Repertoire, "replay", lambda self, *a, **k: replays.append(1) or replay(self, *a, **k)
    )
    run_evolution(run, execution={"backend": "processes", "workers": 2})
    assert len(replays) == 2  # the checkpoint's check, then the resumed ask: no more
    assert_same_run(finished, run)
    a = read_members(list_checkpoints(finished)[-1])[1]
    b = read_members(list_checkpoints(run)[-1])[1]
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


@pytest.mark.parametrize(
    "key, edit",
    [
        ("objective", lambda v: v * (1 + 1e-12)),  # an archive value changed
        ("history", lambda v: np.where(np.arange(v.size).reshape(v.shape) == 30, v + 1e-3, v)),
        ("cells", lambda v: v[::-1].copy()),
    ],
)
def test_a_forged_archive_is_refused_in_one_line(finished, tmp_path, key, edit):
    run = tmp_path / "forged"
    shutil.copytree(finished, run)
    for p in (run / "checkpoints").iterdir():
        if p != list_checkpoints(run)[-1]:
            p.unlink()
    path = list_checkpoints(run)[-1]

    def forge(header, arrays):
        arrays[f"strategy.{key}"] = edit(arrays[f"strategy.{key}"])
        return header, arrays

    rewrite(path, forge)
    code, _, err = cli("resume", str(run))
    assert code == 2 and "does not belong to this run" in err, err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "table, words",
    [
        ({"cells": [4]}, "cells: 1 numbers for 2 descriptors"),
        ({"descriptors": ["turn_rate", "turn_rate"], "cells": [2, 2]}, "more than once"),
        ({"turn_rate": [30, -30]}, "low < high"),
        ({"forward_speed": [0, "fast"]}, "forward_speed"),
        ({"cells": [1001, 2]}, "1..1000 cells"),
        ({"descriptors": ["speed"]}, "descriptors"),
        ({"num_emitters": 7, "algorithm": "map_elites"}, "fewer than 1 genome(s) each"),
        ({"num_emitters": 4}, "fewer than 2 genome(s) each"),  # CMA-MAE: 2 each at least
        ({"min_survival": 0}, "min_survival"),
        ({"power_scale_w": float("nan")}, "power_scale_w"),
        ({"algorithm": "me"}, "algorithm"),
        ({"cells": [400, 400]}, "at most 100000"),
        ({"emitters": 3}, "emitters"),
    ],
)
def test_a_bad_repertoire_table_is_one_line(tmp_path, table, words):
    data = json.loads(json.dumps(QD))
    data["search"]["repertoire"].update(table)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    code, out, err = cli("evolve", str(path), "--out", str(tmp_path / "run"))
    assert code == 2 and words in err, err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "run").exists()


def test_generation_0_without_a_standing_gait_is_one_line(tmp_path):
    rep = cfg_with(min_survival=1.0).search
    strategy = Repertoire(rep)
    state = strategy.init(strategy.initial_population(np.random.default_rng(0), np.ones((1, 71))))
    genomes, state = strategy.ask(np.random.default_rng(1), state)
    with pytest.raises(ValueError, match="none of generation 0's 6 gaits"):
        strategy.tell(genomes, np.zeros(6), [_metrics(fell=True)] * 6, state)
