"""The archive of a real repertoire run: ``evogait repertoire`` (table, JSON, heat map,
export by cell or by behaviour, bad input), the exported gait replayed with ``evogait
simulate``, the heat map's panels, and the report's repertoire section."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from evogait.cli import main
from evogait.errors import InputError
from evogait.evolve.checkpoint import find_latest, load_checkpoint
from evogait.viz.repertoire import Archive, Axis, find_cell, nearest_cell, plot_archive

# QD_RUN: 8 gaits a generation from the fast gait and 'ready', 3 generations
# of 2 s each on the 1.7 kg robot over an 8 x 6 grid (about 15 s on 2 cores).
QD_RUN = {
    "name": "qdtiny",
    "seed": 3,
    "search": {
        "strategy": "repertoire",
        "representation": "oscillator",
        "population_size": 8,
        "init": {"gait": "fast"},
        "oscillator": {"symmetric": False, "drive": [7, 8]},
        "period": {"evolve": True, "min_s": 0.4, "max_s": 2.0},
        "repertoire": {"num_emitters": 2, "cells": [8, 6], "seeds": ["ready"]},
    },
    "simulation": {"duration_s": 2.0},
    "stages": [{"mass_kg": 1.7, "generations": 3}],
}
WIDTHS = np.array([0.4, 120.0])  # the grid's ranges: -0.15..0.25 m/s, -60..60 deg/s


@pytest.fixture(scope="module")
def qd_run(tmp_path_factory):
    from evogait.evolve.config import parse_config
    from evogait.evolve.runner import create_run, run_evolution

    run_dir = tmp_path_factory.mktemp("runs") / "qd"
    create_run(parse_config(QD_RUN), run_dir)
    run_evolution(run_dir)
    return run_dir


@pytest.fixture(scope="module")
def archive(qd_run):
    """The newest checkpoint's archive arrays and the last log row."""
    state = load_checkpoint(find_latest(qd_run))["strategy_state"]
    rows = [json.loads(x) for x in (qd_run / "metrics.jsonl").read_text().splitlines()]
    return state, rows[-1]


def _cli(capsys, *args):
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _refused(capsys, *args) -> str:
    code, out, err = _cli(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    assert out == "" and "Traceback" not in err
    return lines[0]


def _digest(folder):
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _coords(cells):
    return np.stack(np.unravel_index(cells, (8, 6)), axis=1)


# -- the table and its JSON ------------------------------------------------------------


def test_the_table_lists_every_filled_cell_in_grid_order(qd_run, archive, capsys):
    state, last = archive
    code, out, err = _cli(capsys, "repertoire", qd_run)
    assert code == 0, err
    lines = out.splitlines()
    num = len(state["cells"])
    assert num == last["cells_filled"] > 0
    assert lines[0] == (
        f"qdtiny: stage 1 of 1 (1.70 kg), generation 2 (checkpoints/s00_g000002.npz): {num} "
        f"of 48 cells filled (coverage {100 * num / 48:.1f} %), QD score "
        f"{last['qd_score']:.4f}"
    )
    assert lines[1].split("  ")[0] == "cell" and lines[1].endswith("power (W)  found")
    assert len(lines) == 2 + num
    edges = [np.linspace(-0.15, 0.25, 9), np.linspace(-60, 60, 7)]
    for line, c, m, obj, found in zip(lines[2:], _coords(state["cells"]), state["measures"],
                                      state["objective"], state["found"], strict=True):  # fmt: skip
        fields = line.split()
        assert fields[0] == f"{c[0]},{c[1]}"  # ascending grid index: sorted by descriptors
        for axis in range(2):  # each measured descriptor inside its cell's range
            lo, hi = edges[axis][c[axis]], edges[axis][c[axis] + 1]
            assert lo - 1e-12 <= m[axis] < hi or c[axis] in (0, len(edges[axis]) - 2)
            assert float(fields[3 + axis]) == float(f"{m[axis]:.4g}")
        assert float(fields[5]) == float(f"{obj:.4g}") and fields[-1] == str(found)


def test_json_holds_the_checkpoints_arrays_and_the_logged_qd_score(qd_run, archive, capsys):
    state, last = archive
    code, out, err = _cli(capsys, "repertoire", qd_run, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert (doc["stage"], doc["generation"], doc["mass_kg"]) == (1, 2, 1.7)
    assert doc["num_cells"] == 48 and doc["num_filled"] == last["cells_filled"]
    assert doc["coverage"] == last["coverage"] and doc["qd_score"] == last["qd_score"]
    assert [a["name"] for a in doc["axes"]] == ["forward_speed", "turn_rate"]
    cells = doc["cells"]
    assert [c["cell"] for c in cells] == _coords(state["cells"]).tolist()
    assert [c["objective"] for c in cells] == state["objective"].tolist()
    assert [c["power_w"] for c in cells] == state["power_w"].tolist()
    assert [list(c["descriptors"].values()) for c in cells] == state["measures"].tolist()
    assert max(c["objective"] for c in cells) == last["archive_best"]
    # Hand-computed boundaries; the edge cells are open (pyribs clips into them).
    speed = [None, -0.1, -0.05, 0.0, 0.05, 0.1, 0.15, 0.2, None]
    turn = [None, -40.0, -20.0, 0.0, 20.0, 40.0, None]
    for c in cells:
        i, j = c["cell"]
        want = {"forward_speed": speed[i : i + 2], "turn_rate": turn[j : j + 2]}
        assert c["ranges"] == want


# -- export ----------------------------------------------------------------------------


def _simulate(capsys, path) -> dict:
    """The gait file played as ``evogait simulate`` plays it, for the run's 2 s at 1.7 kg
    on the nominal robot (the run is nominal)."""
    code, out, err = _cli(capsys, "simulate", "--gait", path, "--mass", "1.7",
                          "--duration", "2.0", "--json")  # fmt: skip
    assert code == 0, err
    return json.loads(out)


def test_every_exported_cell_replays_to_its_stored_descriptors(qd_run, archive, tmp_path, capsys):
    state, _ = archive
    for k, (c, m) in enumerate(zip(_coords(state["cells"]), state["measures"], strict=True)):
        out = tmp_path / f"cell{k}.json"
        code, stdout, err = _cli(capsys, "repertoire", qd_run, "--export", out,
                                 "--cell", f"{c[0]},{c[1]}")  # fmt: skip
        assert code == 0, err
        assert stdout.splitlines()[-1] == f"cell {c[0]},{c[1]} -> {out}"
        meta = json.loads(out.read_text())["meta"]
        assert meta["repertoire"] is True and meta["cell"] == c.tolist()
        assert (meta["run"], meta["seed"], meta["stage"], meta["mass_kg"]) == ("qdtiny", 3, 1, 1.7)
        assert meta["objective"] == state["objective"][k]
        assert meta["survival"] == state["survival"][k] and meta["generation"] == state["found"][k]
        assert list(meta["descriptors"].values()) == m.tolist()
        played = _simulate(capsys, out)
        # Nominal and deterministic: the very numbers the archive was told.
        assert played["forward_speed_m_s"] == m[0] and played["turn_rate_deg_s"] == m[1]
        assert played["energy_j"] / played["sim_time_s"] == state["power_w"][k]
        assert not played["fell"] and state["objective"][k] == 1 / (1 + state["power_w"][k] / 5)


def test_export_by_behaviour_takes_the_nearest_filled_cell(qd_run, archive, tmp_path, capsys):
    state, _ = archive
    for speed, turn in ((0.25, -60.0), (0.0, 0.0), (0.1, 30.0), (-0.15, 45.0)):
        d = np.sqrt((((state["measures"] - [speed, turn]) / WIDTHS) ** 2).sum(axis=1))
        want = _coords(state["cells"])[np.argmin(d)]
        out = tmp_path / f"v{speed}_{turn}.json"
        code, stdout, err = _cli(capsys, "repertoire", qd_run, "--export", out,
                                 "--speed", speed, "--turn", turn)  # fmt: skip
        assert code == 0, err
        assert stdout.splitlines()[-1].startswith(f"cell {want[0]},{want[1]} (nearest to ")
        meta = json.loads(out.read_text())["meta"]
        assert meta["cell"] == want.tolist()
        assert meta["requested"] == {"forward_speed_m_s": speed, "turn_rate_deg_s": turn}


def _archive(axes, coords, objective, measures) -> Archive:
    """An Archive built from arrays (as the checkpoint holds them: ascending cells)."""
    dims = tuple(a.cells for a in axes)
    cells = np.ravel_multi_index(np.array(coords).T, dims)
    o = np.argsort(cells)
    n = len(cells)
    return Archive(tuple(axes), cells[o], np.zeros((n, 3)), np.asarray(objective, float)[o],
                   np.asarray(measures, float)[o], np.ones(n), np.ones(n),
                   np.zeros(n, dtype=np.int64), stage=1, generation=4, mass_kg=1.7)  # fmt: skip


SPEED = Axis("forward_speed", -0.15, 0.25, 8)
TURN = Axis("turn_rate", -60.0, 60.0, 6)
LATERAL = Axis("lateral_speed", -0.1, 0.1, 3)


def test_nearest_cell_weighs_each_axis_by_its_range():
    # Target (0 m/s, 0 deg/s). A is 0.2 m/s off, B 5 deg/s off: in raw units A is nearer
    # (0.2 < 5), in range widths (0.4 m/s, 120 deg/s) B is: 0.2 / 0.4 = 0.5 > 5 / 120.
    a = _archive((SPEED, TURN), [(7, 3), (3, 3)], [0.5, 0.6], [[0.2, 0.0], [0.0, 5.0]])
    k, dist = nearest_cell(a, {"forward_speed": 0.0, "turn_rate": 0.0})
    assert a.coords[k].tolist() == [3, 3] and dist == 5 / 120
    k, dist = nearest_cell(a, {"forward_speed": 0.3, "turn_rate": 60.0})  # beyond the grid
    assert a.coords[k].tolist() == [7, 3] and dist == pytest.approx(np.hypot(0.25, 0.5))
    assert a.coords[find_cell(a, (7, 3))].tolist() == [7, 3]
    with pytest.raises(InputError, match=r"\(forward_speed, turn_rate\) has no lateral_speed"):
        nearest_cell(a, {"forward_speed": 0.0, "turn_rate": 0.0, "lateral_speed": 0.0})
    with pytest.raises(InputError, match="also needs turn_rate"):
        nearest_cell(a, {"forward_speed": 0.0})
    with pytest.raises(InputError, match=r"`cell` 3,2 \(forward_speed 0..0.05 m/s, turn_rate "):
        find_cell(a, (3, 2))


def test_cell_ranges_are_pyribs_boundaries_with_open_edge_cells():
    from ribs.archives import GridArchive

    assert SPEED.edges().tolist() == [-0.15, -0.1, -0.05, 0.0, 0.05, 0.1, 0.15, 0.2, 0.25]
    assert [SPEED.range_text(i) for i in (0, 3, 7)] == ["<-0.1", "0..0.05", ">=0.2"]
    assert SPEED.cell_range(0) == (None, -0.1) and TURN.cell_range(2) == (-20.0, 0.0)
    assert Axis("turn_rate", -60, 60, 1).range_text(0) == "any"
    # What lands where: pyribs' own index of descriptors inside, on and beyond the edges.
    grid = GridArchive(solution_dim=1, dims=(8, 6), ranges=[(-0.15, 0.25), (-60, 60)])
    m = np.array([[0.0, 0.0], [-0.5, -100.0], [0.7, 100.0], [0.049, -20.0]])
    want = [(3, 3), (0, 0), (7, 5), (3, 2)]
    got = np.stack(np.unravel_index(grid.index_of(m), (8, 6)), axis=1).tolist()
    assert got == [list(w) for w in want]


# -- the heat map ----------------------------------------------------------------------


def _mesh(ax):
    (mesh,) = [c for c in ax.collections if hasattr(c, "get_array") and c.get_array() is not None
               and c.get_array().ndim == 2]  # fmt: skip
    return mesh.get_array()


def test_the_heat_map_is_the_grid_of_objectives_with_empty_cells_blank(qd_run, archive):
    from evogait.viz.repertoire import load_archive

    state, _ = archive
    fig = plot_archive(load_archive(qd_run))
    ax, bar = fig.axes  # the map and its colour bar
    values = _mesh(ax)  # (turn cells, speed cells): rows are y
    assert values.shape == (6, 8) and values.mask.sum() == 48 - len(state["cells"])
    c = _coords(state["cells"])
    np.testing.assert_array_equal(values[c[:, 1], c[:, 0]], state["objective"])
    assert ax.get_xlabel() == "forward speed (m/s, + forward)"
    assert ax.get_ylabel() == "turn rate (deg/s, + left)"
    assert ax.get_xlim() == (-0.15, 0.25) and ax.get_ylim() == (-60.0, 60.0)
    assert bar.get_ylabel() == "objective\nsurvival / (1 + power / 5 W)"
    assert sorted(t.get_text() for t in ax.texts) == sorted(f"{i},{j}" for i, j in c)
    dots = ax.collections[-1].get_offsets()
    np.testing.assert_array_equal(dots, state["measures"])  # all inside the ranges here


def test_one_and_three_axis_grids_are_a_strip_and_one_panel_per_slice():
    strip = plot_archive(_archive((SPEED,), [(1,), (7,)], [0.3, 0.6], [[-0.09], [0.4]]))
    assert len(strip.axes) == 2 and list(strip.axes[0].get_yticks()) == []
    values = _mesh(strip.axes[0])
    assert values.shape == (1, 8) and values[0, 1] == 0.3 and values[0, 7] == 0.6
    assert values.mask.sum() == 6
    assert strip.axes[0].collections[-1].get_offsets()[:, 0].tolist() == [-0.09, 0.25]  # clipped

    coords = [(1, 2, 0), (4, 3, 1), (7, 5, 2), (4, 3, 2)]
    measures = [[-0.09, -10, -0.08], [0.06, 5, 0.0], [0.4, 59, 0.09], [0.07, 6, 0.05]]
    cube = plot_archive(_archive((SPEED, TURN, LATERAL), coords, [0.3, 0.9, 0.6, 0.2], measures))
    panels = cube.axes[:-1]
    assert len(panels) == 3
    assert [ax.get_title() for ax in panels] == [
        "lateral speed <-0.03333 m/s (cell 0)",
        "lateral speed -0.03333..0.03333 m/s (cell 1)",
        "lateral speed >=0.03333 m/s (cell 2)",
    ]
    assert [int((~_mesh(ax).mask).sum()) for ax in panels] == [1, 1, 2]
    assert _mesh(panels[2])[3, 4] == 0.2 and _mesh(panels[1])[3, 4] == 0.9
    # More than MAX_SLICES cells on the third axis: one panel, the maximum over it.
    deep = Axis("lateral_speed", -0.1, 0.1, 20)
    coords = [(1, 2, 0), (4, 3, 1), (4, 3, 12), (7, 5, 2)]
    top = plot_archive(_archive((SPEED, TURN, deep), coords, [0.3, 0.9, 0.2, 0.6], measures))
    (panel, _) = top.axes
    assert panel.get_title() == "maximum over lateral speed"
    assert _mesh(panel)[3, 4] == 0.9 and int((~_mesh(panel).mask).sum()) == 3
    assert sorted(t.get_text() for t in panel.texts) == ["1,2,0", "4,3,1", "7,5,2"]


@pytest.mark.parametrize(
    "suffix, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")]
)
def test_plot_writes_the_heat_map(qd_run, tmp_path, capsys, suffix, magic):
    path = tmp_path / f"map{suffix}"
    code, out, err = _cli(capsys, "repertoire", qd_run, "--plot", path)
    assert code == 0, err
    assert out.splitlines()[-1] == str(path) and path.read_bytes()[: len(magic)] == magic


# -- bad input -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, message",
    [
        (["--speed", "0.1"], "--speed/--turn/--lateral chooses the cell to export: give --export"),
        (["--cell", "2,2"], "--cell chooses the cell to export: give --export FILE.json too"),
        (["--export", "x.json"], "--export needs the cell: --cell i,j or --speed V --turn W"),
        (["--export", "x.json", "--cell", "2,2", "--turn", "0"], "either --cell or --speed"),
        (["--export", "x.txt", "--cell", "2,2"], "--export must name a .json gait file"),
        (["--plot", "x.gif"], "--plot must end in .png, .svg or .pdf"),
        (
            ["--export", "x.json", "--cell", "8,0"],
            "--cell 8,0 is outside the grid (forward_speed 0..7, turn_rate 0..5)",
        ),
        (
            ["--export", "x.json", "--cell", "2"],
            "--cell 2: the grid has 2 axes (forward_speed, turn_rate), so give 2 coordinates",
        ),
        (
            ["--export", "x.json", "--cell", "0,0"],
            "--cell 0,0 (forward_speed <-0.1 m/s, turn_rate <-40 deg/s) is empty",
        ),
        (["--export", "x.json", "--cell", "a,b"], "'--cell': 'a' is not a whole number"),
        (["--export", "x.json", "--cell", "1,2,3,4"], "is not i,j[,k]"),
        (["--export", "x.json", "--cell", "1,-1"], "-1 is outside 0..999"),
        (
            ["--export", "x.json", "--speed", "0.1", "--turn", "0", "--lateral", "0"],
            "--lateral: this run's grid has no lateral_speed axis (its axes: forward_speed, "
            "turn_rate)",
        ),
        (
            ["--export", "x.json", "--speed", "0.1"],
            "give --speed --turn (one value per axis of this run's grid); missing --turn",
        ),
        (
            ["--export", "x.json", "--speed", "nan", "--turn", "0"],
            "'--speed': 'nan' is not a finite number",
        ),
    ],
)
def test_bad_arguments_are_one_line_and_status_2(qd_run, tmp_path, capsys, monkeypatch, args,
                                                  message):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert message in _refused(capsys, "repertoire", qd_run, *args)
    assert list(tmp_path.iterdir()) == []


def test_runs_without_a_repertoire_are_one_line(tmp_path, capsys):
    from evogait.evolve.config import parse_config
    from evogait.evolve.runner import create_run

    line = _refused(capsys, "repertoire", tmp_path / "nope")
    assert line.endswith("nope: no such run directory")
    ga = create_run(parse_config({"name": "ga", "stages": [{"mass_kg": 0.58, "generations": 1}]}),
                    tmp_path / "ga")  # fmt: skip
    line = _refused(capsys, "repertoire", ga)
    assert "strategy 'thesis_ga' has no repertoire (only strategy 'repertoire' runs" in line
    fresh = create_run(parse_config(QD_RUN), tmp_path / "fresh")  # made, never run
    line = _refused(capsys, "repertoire", fresh)
    assert line.endswith("fresh: no checkpoint yet (no generation has finished)")


def test_an_empty_archive_is_refused_with_one_line():
    from evogait.viz.repertoire import require_filled
    from evogait.viz.rundata import RunReadError

    empty = _archive((SPEED, TURN), np.zeros((0, 2), dtype=int), [], np.zeros((0, 2)))
    assert empty.num_filled == 0 and empty.qd_score == 0.0 and empty.coverage == 0.0
    with pytest.raises(RunReadError, match="the archive is empty .* no gait has entered a cell"):
        require_filled(empty)
    with pytest.raises(RunReadError, match="the archive is empty"):
        nearest_cell(empty, {"forward_speed": 0.0, "turn_rate": 0.0})


def test_outputs_follow_the_one_rule(qd_run, archive, tmp_path, capsys):
    state, _ = archive
    c = _coords(state["cells"])[0]
    cell = f"{c[0]},{c[1]}"
    before = _digest(qd_run)
    for name in ("config.json", "best.json", "new.json"):
        line = _refused(capsys, "repertoire", qd_run, "--export", qd_run / name, "--cell", cell,
                        "--force")  # fmt: skip
        assert "lies among the files of run directory" in line
    line = _refused(capsys, "repertoire", qd_run, "--plot", qd_run / "checkpoints" / "m.png")
    assert "lies among the files of run directory" in line
    out = tmp_path / "gait.json"
    out.write_text("{}")
    assert "exists; pass --force to overwrite it" in _refused(
        capsys, "repertoire", qd_run, "--export", out, "--cell", cell
    )
    assert main(["repertoire", str(qd_run), "--export", str(out), "--cell", cell, "--force"]) == 0
    assert json.loads(out.read_text())["meta"]["cell"] == c.tolist()
    assert _digest(qd_run) == before


# -- the report ------------------------------------------------------------------------


def test_the_report_of_a_repertoire_run_shows_its_map_and_progress(qd_run, archive, tmp_path):
    from evogait.viz.report import build_report

    state, _ = archive
    rows = [json.loads(x) for x in (qd_run / "metrics.jsonl").read_text().splitlines()]
    res = build_report(qd_run, tmp_path / "report", video=False)
    page = (tmp_path / "report" / "index.html").read_text()
    assert "<h2>Repertoire</h2>" in page
    assert 'src="repertoire.png"' in page and 'src="qd_progress.png"' in page
    assert f"{len(state['cells'])} of 48 cells filled" in page
    for stem in ("repertoire", "qd_progress"):
        assert (tmp_path / "report" / f"{stem}.png").stat().st_size > 10_000
    top, bottom = res["figures"]["qd_progress"].axes
    assert top.lines[0].get_ydata().tolist() == [r["qd_score"] for r in rows]
    assert bottom.lines[0].get_ydata().tolist() == [100 * r["coverage"] for r in rows]
    values = _mesh(res["figures"]["repertoire"].axes[0])
    assert int((~values.mask).sum()) == len(state["cells"])
