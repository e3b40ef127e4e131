"""One rule for every writer (evogait.outputs.check_output): an existing output needs
--force; even with --force a command never writes onto one of its own inputs, nor among
the files of a run directory. Each refusal is one stderr line, exit 2, before any work,
and leaves every file as it was."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from evogait.cli import main
from evogait.evolve.config import parse_config
from evogait.evolve.runner import create_run, run_evolution
from evogait.outputs import OutputError, OutputExistsError, check_output, run_dir_of

# 6 individuals, 1 cycle of the original played 4.3x faster, 2 generations of NSGA-II.
NSGA = {
    "name": "nsga",
    "strategy": "nsga2",
    "population_size": 6,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.2},
    "stages": [{"mass_kg": 0.58, "generations": 2}],
}


def digest(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` and its SHA-256: what 'left as it was' means."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def nsga_run(tmp_path_factory) -> Path:
    run = create_run(parse_config(NSGA), tmp_path_factory.mktemp("runs") / "nsga")
    run_evolution(run)
    return run


def refused(capsys, *args: str) -> str:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    assert "Traceback" not in err
    return lines[0]


# -- the rule itself ---------------------------------------------------------------------


def test_the_rule_on_plain_paths(tmp_path):
    new = tmp_path / "new.json"
    assert check_output(new) == new
    new.write_text("{}")
    with pytest.raises(OutputExistsError):
        check_output(new)
    assert check_output(new, force=True) == new
    with pytest.raises(OutputError, match="input"):
        check_output(new, force=True, inputs=[tmp_path / "." / "new.json"])
    (tmp_path / "link.json").symlink_to(new)
    with pytest.raises(OutputError, match="input"):  # a link to an input is the input
        check_output(tmp_path / "link.json", force=True, inputs=[new])
    with pytest.raises(OutputError, match="does not exist"):
        check_output(tmp_path / "nowhere" / "x.json", force=True)
    with pytest.raises(OutputExistsError, match="folder"):
        check_output(tmp_path, force=True)


def test_nothing_is_written_among_a_run_directorys_files(nsga_run, tmp_path):
    assert run_dir_of(nsga_run / "config.json") == nsga_run.resolve()
    assert run_dir_of(nsga_run / "checkpoints" / "x.npz") == nsga_run.resolve()
    assert run_dir_of(nsga_run / "report" / "index.html") == nsga_run.resolve()  # in its tree
    assert run_dir_of(tmp_path / "x.json") is None
    for path in (nsga_run / "config.json", nsga_run / "new.json", nsga_run / "checkpoints" / "a"):
        with pytest.raises(OutputError, match="run directory"):
            check_output(path, force=True)
    with pytest.raises(OutputError, match="run directory"):
        check_output(nsga_run, folder=True, force=True)
    with pytest.raises(OutputError, match="run directory"):  # only `report` writes there
        check_output(nsga_run / "report", folder=True)
    own = check_output(nsga_run / "report", folder=True, report_of=nsga_run)
    assert own == nsga_run / "report"


# -- the commands ------------------------------------------------------------------------


def test_front_never_overwrites_the_runs_own_files(nsga_run, tmp_path, capsys):
    before = digest(nsga_run)
    for name in ("config.json", "best.json", "front_stage1.json", "new.json"):
        for force in ([], ["--force"]):
            out = nsga_run / name
            line = refused(capsys, "front", nsga_run, "--export", 1, "--out", out, *force)
            assert "run directory" in line
    line = refused(capsys, "front", nsga_run, "--plot", nsga_run / "front.png", "--force")
    assert "run directory" in line
    assert digest(nsga_run) == before
    assert main(["front", str(nsga_run)]) == 0  # the run still reads


def test_front_refuses_an_existing_file_without_force(nsga_run, tmp_path, capsys):
    out = tmp_path / "member.json"
    out.write_text("keep me")
    assert "exists" in refused(capsys, "front", nsga_run, "--export", 1, "--out", out)
    assert out.read_text() == "keep me"
    assert main(["front", str(nsga_run), "--export", "1", "--out", str(out), "--force"]) == 0
    assert out.read_text().startswith("{")


def test_report_and_compare_keep_to_their_own_folders(nsga_run, tmp_path, capsys):
    before = digest(nsga_run)
    assert "run directory" in refused(capsys, "report", nsga_run, "--out", nsga_run, "--no-video")
    assert "run directory" in refused(
        capsys, "compare", nsga_run, "--out", nsga_run / "checkpoints", "--force"
    )
    assert digest(nsga_run) == before
    mine = tmp_path / "site"
    mine.mkdir()
    (mine / "index.html").write_text("my own page")
    (mine / "notes.txt").write_text("mine too")
    line = refused(capsys, "compare", nsga_run, "--out", mine)
    assert "not an evogait report" in line and (mine / "index.html").read_text() == "my own page"
    assert main(["compare", str(nsga_run), "--out", str(mine), "--force"]) == 0
    assert (mine / "notes.txt").read_text() == "mine too"  # other names are kept


def test_a_report_folder_is_replaced_by_the_next_report(nsga_run, tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", str(nsga_run), "--out", str(out)]) == 0
    first = (out / "data.json").read_bytes()
    assert main(["compare", str(nsga_run), "--out", str(out)]) == 0  # an earlier report
    assert (out / "data.json").read_bytes() == first


def test_plot_and_video_refuse_an_existing_output_without_force(tmp_path, capsys):
    for cmd, name in (("plot", "g.png"), ("video", "g.mp4")):
        out = tmp_path / name
        out.write_text("keep me")
        assert "exists" in refused(capsys, cmd, "original", "--out", out)
        assert out.read_text() == "keep me"
    assert main(["plot", "original", "--out", str(tmp_path / "g.png"), "--force"]) == 0
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"


def test_export_import_record_pose_never_write_onto_their_inputs(tmp_path, capsys):
    gait = tmp_path / "g.json"
    assert main(["export", "ready", "--format", "mtn", "--out", str(tmp_path / "g.mtn")]) == 0
    mtn = tmp_path / "g.mtn"
    assert main(["import", str(mtn), "--pages", "1-1", "--out", str(gait)]) == 0
    before = digest(tmp_path)
    cal = tmp_path / "cal.json"
    cases = [
        ["export", gait, "--format", "mtn", "--out", gait, "--force"],
        ["import", mtn, "--pages", "1-1", "--out", mtn, "--force"],
        ["record", gait, "--port", "/dev/null-evogait", "--out", gait, "--force"],
    ]
    for args in cases:
        assert "input" in refused(capsys, *args)
    assert digest(tmp_path) == before
    cal.write_text("{}")
    line = refused(
        capsys, "pose", "--port", "/dev/null-evogait", "--calibration", cal,
        "--save-calibration", cal, "--force",
    )  # fmt: skip
    assert "input" in line or "calibration" in line  # refused before the port is opened
    assert cal.read_text() == "{}"


# -- a run's whole tree and every input, for every writer --------------------------------

STOCK = Path(__file__).parent / "data" / "stock_typea" / "typea_loops.mtn"


@pytest.fixture(scope="module")
def tree_run(tmp_path_factory) -> Path:
    """A run with its TensorBoard events, a folder of the user's inside it, and decoys of
    every writer's suffix in both (what a writer aimed there would replace)."""
    cfg = parse_config({**NSGA, "logging": {"tensorboard": True}})
    run = create_run(cfg, tmp_path_factory.mktemp("runs") / "tree")
    run_evolution(run)
    (run / "notes" / "sub").mkdir(parents=True)
    for folder in (run / "tensorboard", run / "notes" / "sub"):
        for suffix in (".json", ".mtn", ".png", ".mp4", ".toml"):
            (folder / f"decoy{suffix}").write_text("the run's own")
    return run


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """Input files of every kind, each named as a writer's output could be."""
    import shutil

    from evogait.gait import load_gait, save_gait

    d = tmp_path_factory.mktemp("inputs")
    gait = load_gait("fast")
    for name in ("g.json", "g.png", "g.mp4", "member.mtn", "setgait.mp4"):
        save_gait(gait, d / name)
    shutil.copy(STOCK, d / "base.mtn")
    shutil.copy(STOCK, d / "stock.mtn")
    (d / "bal.toml").write_text("[balance]\nenabled = true\n")
    (d / "cal.json").write_text('{"robot": "bioloid-a"}\n')
    (d / "set.toml").write_text(
        'base = "stock:stock.mtn"\n[gaits]\nforward = "g.json"\nturn-left = "setgait.mp4"\n'
    )
    proj = d / "proj"  # a project folder whose Makefile is also the set's stock base
    proj.mkdir()
    shutil.copy(STOCK, proj / "Makefile")
    (proj / "README.md").write_text("old readme")
    return {p.name: p for p in d.rglob("*") if p.is_file()} | {"dir": d, "proj": proj}


def file_writers(run: Path, i: dict[str, Path]) -> dict[str, tuple[str, list]]:
    """Writer -> (the suffix its output needs, its arguments before ``--out`` etc.)."""
    port = "/dev/null-evogait"
    return {
        "export gait": (".mtn", ["export", i["g.json"], "--format", "mtn", "--out"]),
        "export mtn-set": (
            ".mtn",
            [
                "export",
                "--set",
                i["set.toml"],
                "--format",
                "mtn-set",
                "--base",
                i["base.mtn"],
                "--out",
            ],
        ),  # fmt: skip
        "import": (".json", ["import", i["base.mtn"], "--pages", "36-39", "--out"]),
        "record": (".json", ["record", i["g.json"], "--port", port, "--out"]),
        "pose": (".json", ["pose", "--port", port, "--save-calibration"]),
        "identify": (".toml", ["identify", i["cal.json"], "--out"]),
        "front --export": (".json", ["front", run, "--export", 1, "--out"]),
        "front --plot": (".png", ["front", run, "--plot"]),
        "repertoire --export": (".json", ["repertoire", run, "--cell", "0,0", "--export"]),
        "repertoire --plot": (".png", ["repertoire", run, "--plot"]),
        "plot": (".png", ["plot", i["g.json"], "--out"]),
        "video": (".mp4", ["video", i["g.json"], "--out"]),
        "drive --video": (".mp4", ["drive", "--goal", "0.1,0", "--set", i["set.toml"], "--video"]),
    }


FOLDER_WRITERS = {
    "export cm530-c": lambda i: ["export", i["g.json"], "--format", "cm530-c", "--out"],
    "export --set cm530-c": lambda i: [
        "export",
        "--set",
        i["set.toml"],
        "--format",
        "cm530-c",
        "--out",
    ],  # fmt: skip
    "report": lambda i: ["report", "RUN", "--no-video", "--out"],
    "compare": lambda i: ["compare", "RUN", "--out"],
    "evolve": lambda i: ["evolve", "--out"],
}


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("writer", sorted(file_writers(Path(), {k: Path() for k in (
    "g.json", "set.toml", "base.mtn", "cal.json")})))  # fmt: skip
def test_no_writer_writes_in_a_runs_tree(writer, force, tree_run, inputs, capsys):
    """Aimed into the run's tensorboard/ folder or a folder of the user's inside the run,
    onto a file or beside one, with or without --force: refused, the run as it was."""
    suffix, args = file_writers(tree_run, inputs)[writer]
    before = digest(tree_run)
    for folder in (tree_run / "tensorboard", tree_run / "notes" / "sub"):
        for target in (folder / f"decoy{suffix}", folder / f"new{suffix}"):
            line = refused(capsys, *args, target, *(["--force"] if force else []))
            assert "run directory" in line, (writer, target, line)
    assert digest(tree_run) == before


def test_an_event_file_is_never_replaced(tree_run, inputs, capsys):
    before = digest(tree_run)
    (event,) = (tree_run / "tensorboard").glob("events.*")
    for args in (
        ["export", inputs["g.json"], "--format", "mtn", "--out", event, "--force"],
        ["import", inputs["base.mtn"], "--pages", "36-39", "--out", event, "--force"],
    ):
        assert "run directory" in refused(capsys, *args)
    assert digest(tree_run) == before


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("writer", sorted(FOLDER_WRITERS))
def test_no_folder_writer_writes_in_a_runs_tree(writer, force, tree_run, inputs, capsys):
    """A CM-530 project, a report, a comparison or a new run in a run's tree: refused."""
    args = [tree_run if a == "RUN" else a for a in FOLDER_WRITERS[writer](inputs)]
    flags = ["--force"] if force and writer != "evolve" else []  # evolve never replaces
    before = digest(tree_run)
    for target in (tree_run / "tensorboard", tree_run / "notes" / "sub",
                   tree_run / "notes" / "new", tree_run / "checkpoints"):  # fmt: skip
        line = refused(capsys, *args, target, *flags)
        assert "run directory" in line, (writer, target, line)
    if writer != "report":  # the report's own folder is report's alone
        assert "run directory" in refused(capsys, *args, tree_run / "report", *flags)
    assert digest(tree_run) == before


def test_report_still_writes_its_own_folder(nsga_run):
    assert main(["report", str(nsga_run), "--no-video"]) == 0
    assert (nsga_run / "report" / "index.html").is_file()
    assert main(["report", str(nsga_run), "--no-video", "--out", str(nsga_run / "report")]) == 0


def _onto_inputs(i: dict[str, Path]) -> list[tuple[str, list, Path]]:
    """(writer, its arguments but the output, an input the output may not be)."""
    setx = ["export", "--set", i["set.toml"], "--format", "mtn-set", "--base", i["base.mtn"],
            "--calibration", i["cal.json"], "--out"]  # fmt: skip
    gait = ["export", i["g.json"], "--format", "mtn", "--calibration", i["cal.json"],
            "--balance", i["bal.toml"], "--out"]  # fmt: skip
    drive = ["drive", "--goal", "0.1,0", "--set", i["set.toml"], "--video"]
    return [
        *[("export gait", gait, i[n]) for n in ("g.json", "cal.json", "bal.toml")],
        *[("export mtn-set", setx, i[n])
          for n in ("set.toml", "base.mtn", "cal.json", "stock.mtn", "g.json", "setgait.mp4")],
        ("import", ["import", i["base.mtn"], "--pages", "36-39", "--out"], i["base.mtn"]),
        ("record", ["record", i["g.json"], "--port", "/dev/null-evogait", "--out"], i["g.json"]),
        ("identify", ["identify", i["cal.json"], "--out"], i["cal.json"]),
        ("plot", ["plot", i["g.png"], "--out"], i["g.png"]),
        ("video", ["video", i["g.mp4"], "--out"], i["g.mp4"]),
        ("drive --video", drive, i["setgait.mp4"]),
    ]  # fmt: skip


def test_no_writer_writes_onto_an_input_however_it_was_named(inputs, capsys):
    """Inputs named on the command line, by a --balance file, or by a steering set (its
    stock: base, its gait files): never an output, with or without --force."""
    before = digest(inputs["dir"])
    for writer, args, source in _onto_inputs(inputs):
        for force in ([], ["--force"]):
            line = refused(capsys, *args, source, *force)
            assert "input" in line or "exists" in line, (writer, source, line)
            if force:
                assert "input" in line, (writer, source, line)
    assert digest(inputs["dir"]) == before


def test_a_project_never_replaces_a_file_the_set_was_read_from(inputs, capsys):
    """The set's stock base is the project folder's Makefile: refused whole, nothing
    written (no new steer_main.c beside the old files)."""
    proj = inputs["proj"]
    before = digest(proj)
    for spec in (f"stock:{proj / 'Makefile'}",):
        args = ["export", "--set", spec, "--format", "cm530-c", "--out", proj, "--force"]
        assert "input" in refused(capsys, *args)
    assert digest(proj) == before


# -- a tree of files is written whole or not at all --------------------------------------


def test_a_project_with_a_folder_in_place_of_one_file_is_refused_whole(tmp_path, capsys):
    """The old writer replaced the files one by one and stopped at the folder: new
    sources beside the old Makefile. Now nothing is replaced."""
    proj = tmp_path / "proj"
    args = ["export", "--set", "builtin", "--format", "cm530-c", "--out", str(proj)]
    assert main(args) == 0
    for p in proj.iterdir():
        p.write_text(f"old {p.name}")
    (proj / "README.md").unlink()
    (proj / "README.md").mkdir()  # the last file the project writes
    before = digest(proj)
    line = refused(capsys, *args, "--force")
    assert "README.md" in line
    assert digest(proj) == before and sorted(p.name for p in proj.iterdir()) == sorted(
        [*before, "README.md"]
    )


def test_a_failure_midway_puts_every_old_file_back(tmp_path, monkeypatch):
    """A replace that fails on the second file (a full disk, say): the first file gets
    its old bytes back, the new one is removed, no staging folder is left."""
    import os

    from evogait import atomic
    from evogait.atomic import WriteError, write_tree_atomic

    folder = tmp_path / "proj"
    folder.mkdir()
    (folder / "a.c").write_text("old a")
    (folder / "b.c").write_text("old b")
    (folder / "mine.txt").write_text("the user's")
    before = digest(folder)
    real, calls = os.replace, []

    def failing(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", failing)
    files = {"a.c": "new a", "new.c": "new", "b.c": "new b"}
    with pytest.raises(WriteError, match="No space left"):
        write_tree_atomic(folder, files, force=True)
    monkeypatch.undo()
    assert digest(folder) == before
    assert sorted(p.name for p in folder.iterdir()) == ["a.c", "b.c", "mine.txt"]
    assert write_tree_atomic(folder, files, force=True) == folder  # and it works whole
    assert (folder / "b.c").read_text() == "new b" and (folder / "mine.txt").exists()


def test_every_file_of_a_tree_is_under_the_rule(tmp_path, tree_run):
    from evogait.atomic import write_tree_atomic

    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "input.txt").write_text("read by the command")
    with pytest.raises(OutputError, match="input"):
        write_tree_atomic(folder, {"x": "1", "input.txt": "2"}, True, [folder / "input.txt"])
    with pytest.raises(OutputExistsError, match="input.txt"):
        write_tree_atomic(folder, {"x": "1", "input.txt": "2"})
    with pytest.raises(OutputError, match="run directory"):
        write_tree_atomic(tree_run / "tensorboard", {"x": "1"}, force=True)
    with pytest.raises(OutputError, match="plain file name"):
        write_tree_atomic(folder, {"../x": "1"}, force=True)
    assert sorted(p.name for p in folder.iterdir()) == ["input.txt"]
