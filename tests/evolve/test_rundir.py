"""Run directories: data-only checkpoints, self-verification, append-only log, safe writes.

Each test damages a real run directory the way the audit (issue 9) did and checks that
evogait refuses with one line and exit 2, falls back, or repairs by appending, and never
changes or loses what was there.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from tiny_run import TINY

from evogait.evolve.checkpoint import (
    CheckpointError,
    find_latest,
    list_checkpoints,
    load_checkpoint,
)
from evogait.evolve.config import parse_config
from evogait.evolve.rundir import TIMING_KEYS, RunLock, read_rows
from evogait.evolve.runner import RunDirError, create_run, run_evolution


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "evogait.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def one_line_error(r: subprocess.CompletedProcess, *words: str, progress: bool = False) -> None:
    """Exit 2 and one error line (after progress lines, for commands that print them)."""
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [x for x in r.stderr.strip().splitlines() if not x.startswith("evogait: warning")]
    if progress:
        lines = [x for x in lines if " %, " not in x]
    assert len(lines) == 1 and lines[0].startswith("evogait: error:"), r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def snapshot(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}


def rows_of(run: Path) -> list[dict]:
    rows, bad = read_rows((run / "metrics.jsonl").read_bytes())
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]


def stop_after(generation: int):
    def progress(row: dict) -> None:
        if row["generation"] == generation:
            raise KeyboardInterrupt

    return progress


def partial_run(path: Path, generation: int, **kw) -> Path:
    """A run interrupted right after ``generation`` (0-based) of its first stage."""
    run = create_run(parse_config({**TINY, **kw}), path)
    with pytest.raises(KeyboardInterrupt):
        run_evolution(run, progress_fn=stop_after(generation))
    return run


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted run every repaired run must end equal to."""
    run = create_run(parse_config(TINY), tmp_path_factory.mktemp("ref") / "run")
    run_evolution(run)
    return run


def assert_same_result(run: Path, ref: Path) -> None:
    a, b = load_checkpoint(find_latest(run)), load_checkpoint(find_latest(ref))
    np.testing.assert_array_equal(a["population"], b["population"])
    np.testing.assert_array_equal(a["fitness"], b["fitness"])
    assert (run / "best.json").read_bytes() == (ref / "best.json").read_bytes()
    assert rows_of(run) == rows_of(ref)


def flip_bit(path: Path, where: str) -> None:
    """Flip one bit inside a member's data: 'header', 'population', 'fitness', 'sha256'."""
    data = bytearray(path.read_bytes())
    with np.load(path, allow_pickle=False) as z:
        member = z[where].tobytes()
    start = data.find(member)
    assert start > 0 and data.count(member) == 1
    data[start + len(member) // 2] ^= 0x04
    path.write_bytes(bytes(data))


class _Evil:
    """Unpickling this writes a marker file: what a crafted checkpoint could do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "pwned"))


# --- 1. Opening a run directory never runs code ------------------------------------------


def test_checkpoints_are_data_only_npz(reference):
    path = find_latest(reference)
    assert path.suffix == ".npz"
    with np.load(path, allow_pickle=False) as z:
        assert set(z.files) == {"header", "population", "fitness", "sha256"}
        assert all(z[k].dtype != object for k in z.files)
        header = json.loads(z["header"].tobytes())
    assert header["format"] == "evogait-checkpoint" and header["version"] == 2
    assert len(header["config_sha256"]) == 64


def test_a_crafted_pickle_checkpoint_never_runs(tmp_path):
    run = partial_run(tmp_path / "run", 1)
    marker = tmp_path / "PWNED"
    for p in list_checkpoints(run):
        p.unlink()
    (run / "checkpoints" / "s00_g000003.pkl").write_bytes(pickle.dumps(_Evil(marker)))
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "pickle", "--allow-pickle")
    # report reads crashed runs too: it shows what it can and says why it skipped the rest.
    r = cli("report", str(run), "--no-video", "--out", str(tmp_path / "rep"))
    assert r.returncode == 0, r.stderr
    assert "allow_pickle" in (tmp_path / "rep" / "index.html").read_text()
    cfg = tmp_path / "from_pop.json"
    cfg.write_text(json.dumps({**TINY, "init": {"source": "population", "population": str(run)}}))
    one_line_error(cli("evolve", str(cfg), "--out", str(tmp_path / "b")), "--allow-pickle")
    with pytest.raises(CheckpointError, match="`allow_pickle`"):
        load_checkpoint(run / "checkpoints" / "s00_g000003.pkl")
    assert not marker.exists()
    assert snapshot(run) == before and not (tmp_path / "b").exists()


def test_a_legacy_pickle_checkpoint_resumes_only_when_allowed(tmp_path):
    # evogait 0.1 ran the thesis GA, which never scored its start gait (keep_start off).
    run = partial_run(tmp_path / "run", 1, keep_start=False)
    reference = create_run(parse_config({**TINY, "keep_start": False}), tmp_path / "ref")
    run_evolution(reference)
    state = load_checkpoint(find_latest(run))
    keys = ("stage", "generation", "population", "fitness", "metrics", "history", "stage_bests")
    legacy = {k: state[k] for k in keys}  # what evogait 0.1 pickled
    for p in list_checkpoints(run):
        p.unlink()
    (run / "checkpoints" / "s00_g000001.pkl").write_bytes(
        pickle.dumps({"format": "evogait-checkpoint", "version": 1, **legacy})
    )
    one_line_error(cli("resume", str(run)), "--allow-pickle")
    r = cli("resume", str(run), "--allow-pickle")
    assert r.returncode == 0, r.stderr
    assert "warning" in r.stderr and "legacy pickle" in r.stderr
    assert_same_result(run, reference)


# --- 2. resume verifies what it finds ----------------------------------------------------


def test_a_bit_flipped_only_checkpoint_is_refused(tmp_path):
    run = partial_run(tmp_path / "run", 0)
    (only,) = list_checkpoints(run)
    flip_bit(only, "population")
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "no intact checkpoint", "damaged", "CRC")
    assert snapshot(run) == before


@pytest.mark.parametrize(
    "where", ["header", "population", "fitness", "sha256", "truncated", "rewritten"]
)
def test_a_damaged_latest_checkpoint_falls_back_to_the_older_one(tmp_path, reference, where):
    run = partial_run(tmp_path / "run", 2)
    latest = find_latest(run)
    assert latest.name == "s00_g000002.npz"
    if where == "truncated":
        latest.write_bytes(latest.read_bytes()[:1000])
    elif where == "rewritten":  # a valid zip (CRCs right) whose population was changed
        with np.load(latest, allow_pickle=False) as z:
            members = {k: z[k] for k in z.files}
        members["population"] = members["population"] + 1
        with open(latest, "wb") as f:
            np.savez(f, **members)
    else:
        flip_bit(latest, where)
    logged = (run / "metrics.jsonl").read_bytes()
    r = cli("resume", str(run))
    assert r.returncode == 0, r.stderr
    assert "damaged checkpoint" in r.stderr and "using the older s00_g000001.npz" in r.stderr
    assert_same_result(run, reference)
    # The rows logged before were kept byte for byte; the re-run generation 2 was not
    # logged twice.
    assert (run / "metrics.jsonl").read_bytes().startswith(logged)
    assert len(read_rows((run / "metrics.jsonl").read_bytes())[0]) == 4
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 4


def test_a_checkpoint_of_another_run_is_refused(tmp_path):
    run = partial_run(tmp_path / "run", 1)
    other = partial_run(tmp_path / "other", 2, population_size=10)
    shutil.copy(find_latest(other), run / "checkpoints")
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "belongs to another run")
    assert snapshot(run) == before


@pytest.mark.parametrize(
    "path, value",
    [
        (("seed",), 7),
        (("search", "population_size"), 10),
        (("simulation", "robot"), "bioloid-a-long"),
    ],
)
def test_an_edited_config_is_refused(tmp_path, path, value):
    run = partial_run(tmp_path / "run", 1)
    cfg = json.loads((run / "config.json").read_text())
    *parents, key = path
    node = cfg
    for part in parents:
        node = node[part]
    node[key] = value
    (run / "config.json").write_text(json.dumps(cfg, indent=2))
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "another run")
    assert snapshot(run) == before


def test_execution_settings_in_config_json_may_change(tmp_path, reference):
    run = partial_run(tmp_path / "run", 1)
    cfg = json.loads((run / "config.json").read_text())
    cfg["evaluation"]["workers"] = 1  # where it runs never decides the result
    (run / "config.json").write_text(json.dumps(cfg, indent=2))
    assert cli("resume", str(run)).returncode == 0
    assert_same_result(run, reference)


def test_a_finished_run_without_checkpoints_is_not_restarted(tmp_path, reference):
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    shutil.rmtree(run / "checkpoints")
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "no checkpoint", "metrics.jsonl")
    assert snapshot(run) == before


def test_checkpoints_being_a_file_is_one_line_and_keeps_the_log(tmp_path, reference):
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    shutil.rmtree(run / "checkpoints")
    (run / "checkpoints").write_text("not a folder")
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "not a directory")
    assert snapshot(run) == before


def test_a_log_of_another_run_is_refused(tmp_path):
    run = partial_run(tmp_path / "run", 1)
    lines = (run / "metrics.jsonl").read_text().splitlines()
    row = json.loads(lines[0])
    row["best_fitness"] += 0.5
    (run / "metrics.jsonl").write_text("\n".join([json.dumps(row), *lines[1:]]) + "\n")
    before = snapshot(run)
    one_line_error(cli("resume", str(run)), "metrics.jsonl", "different runs")
    assert snapshot(run) == before


def test_missing_log_rows_are_appended_from_the_checkpoint(tmp_path, reference):
    """A kill between the checkpoint and the log write, or a deleted log."""
    run = partial_run(tmp_path / "run", 2)
    lines = (run / "metrics.jsonl").read_text().splitlines(keepends=True)
    (run / "metrics.jsonl").write_text("".join(lines[:2]))  # generation 2 not logged
    run_evolution(run)
    assert_same_result(run, reference)
    (run / "metrics.jsonl").unlink()
    run_evolution(run)  # finished: only re-logs the checkpoint's history
    assert_same_result(run, reference)


def test_a_line_cut_short_by_a_kill_is_kept_and_skipped(tmp_path, reference):
    run = partial_run(tmp_path / "run", 1)
    with open(run / "metrics.jsonl", "a") as f:
        f.write('{"stage": 1, "generation": 2, "best_fit')  # a write cut off by a kill
    cut = (run / "metrics.jsonl").read_bytes()
    run_evolution(run)
    data = (run / "metrics.jsonl").read_bytes()
    assert data.startswith(cut + b"\n")  # only appended to
    rows, bad = read_rows(data)
    assert bad == 1 and len(rows) == 4
    assert_same_result(run, reference)


def test_done_always_names_an_existing_best_json(tmp_path, reference):
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    (run / "best.json").unlink()
    r = cli("resume", str(run))
    assert r.returncode == 0, r.stderr
    named = Path(r.stdout.strip().split("-> ")[-1])
    assert named.is_file() and named.read_bytes() == (reference / "best.json").read_bytes()


def test_an_edited_best_file_is_left_alone_with_a_warning(tmp_path, reference):
    run = tmp_path / "run"
    shutil.copytree(reference, run)
    (run / "best_stage1.json").write_text('{"mine": true}\n')
    r = cli("resume", str(run))
    assert r.returncode == 0 and "best_stage1.json: differs" in r.stderr
    assert (run / "best_stage1.json").read_text() == '{"mine": true}\n'


# --- creation, temp files and concurrency ------------------------------------------------


def test_a_run_killed_as_its_directory_appeared_is_recreated(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / ".config.json.k3j4h5.tmp").write_text('{"name": "ha')  # killed mid-write
    stale = tmp_path / ".run.abcd.creating"  # killed before its rename, 2 minutes ago
    stale.mkdir()
    (stale / "config.json").write_text("{}")
    os.utime(stale, (time.time() - 120, time.time() - 120))
    one_line_error(cli("resume", str(run)), "no config.json", "created again")
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps({**TINY, "stages": [{"mass_kg": 0.58, "generations": 1}]}))
    r = cli("evolve", str(cfg), "--out", str(run))
    assert r.returncode == 0, r.stderr
    assert not (run / ".config.json.k3j4h5.tmp").exists() and not stale.exists()
    assert (run / "best.json").is_file()


def test_a_run_directory_appears_complete_or_not_at_all(tmp_path, monkeypatch):
    import evogait.evolve.rundir as rundir

    def crash(*a, **k):
        raise KeyboardInterrupt  # a kill between writing config.json and the rename

    monkeypatch.setattr(rundir.os, "rename", crash)
    with pytest.raises(KeyboardInterrupt):
        create_run(parse_config(TINY), tmp_path / "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_stale_temp_files_are_cleaned_on_resume(tmp_path, reference):
    run = partial_run(tmp_path / "run", 1)
    (run / ".metrics.jsonl.x1.tmp").write_text("partial")
    (run / "checkpoints" / ".s00_g000002.npz.y2.tmp").write_bytes(b"PK")
    run_evolution(run)
    assert not list(run.rglob(".*.tmp"))
    assert_same_result(run, reference)


def test_one_process_at_a_time_in_a_run_directory(tmp_path):
    run = partial_run(tmp_path / "run", 0)
    before = snapshot(run)
    with RunLock(run):
        one_line_error(cli("resume", str(run)), "in use by another evogait")
        with pytest.raises(RunDirError, match="in use"):
            run_evolution(run)
    assert snapshot(run) == before


# --- full disk and read-only folders (a real tmpfs) ---------------------------------------


@pytest.fixture
def small_fs(tmp_path):
    """A 2 MiB tmpfs (real ENOSPC / EROFS); skipped where mounting is not permitted."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)], capture_output=True
    )
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def fill(folder: Path) -> Path:
    filler = folder / "filler"
    with open(filler, "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
        except OSError:
            pass
    return filler


def test_full_disk_and_read_only_keep_all_data(small_fs, reference):
    run = partial_run(small_fs / "run", 1)
    before = snapshot(run)
    filler = fill(small_fs)
    one_line_error(cli("resume", str(run)), "No space left")
    assert snapshot(run) == before
    one_line_error(cli("report", str(run), "--no-video"), "No space left", progress=True)
    assert snapshot(run) == before or set(snapshot(run)) - set(before) <= {"report"}
    filler.unlink()
    shutil.rmtree(run / "report", ignore_errors=True)
    subprocess.run(["mount", "-o", "remount,ro", str(small_fs)], check=True)
    one_line_error(cli("resume", str(run)), "Read-only")
    one_line_error(cli("evolve", "--out", str(small_fs / "new")), "Read-only")
    assert snapshot(run) == before
    subprocess.run(["mount", "-o", "remount,rw", str(small_fs)], check=True)
    r = cli("resume", str(run))
    assert r.returncode == 0, r.stderr
    assert_same_result(run, reference)


def test_two_evolves_into_one_folder_make_one_run(tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps({**TINY, "stages": [{"mass_kg": 0.58, "generations": 1}]}))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "evogait.cli", "evolve", str(cfg), "--out", str(out)]
    procs = [subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True) for _ in range(3)]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    codes = sorted(c for c, _ in results)
    assert codes[0] == 0 and all(c == 2 for c in codes[1:]), results
    for code, err in results:
        assert "Traceback" not in err
        if code == 2:
            assert "not empty" in err or "in use" in err, err
    assert (out / "best.json").is_file() and len(rows_of(out)) == 1
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".creating")]
