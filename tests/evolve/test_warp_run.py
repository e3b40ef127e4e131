"""A run on the warp backend (Warp's CPU device): interrupted or killed, it resumes to
the bits of an uninterrupted one; it refuses to continue on the CPU engine."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tiny_run import TINY, assert_same_run, interrupt_after_generation_1

from evogait.evolve.checkpoint import find_latest
from evogait.evolve.config import parse_config
from evogait.evolve.rundir import RunDirError
from evogait.evolve.runner import create_run, run_evolution


def _warp_run(tmp_path: Path, name: str) -> Path:
    cfg = parse_config({**TINY, "evaluation": {"backend": "warp", "device": "cpu"}})
    return create_run(cfg, tmp_path / name)


@pytest.fixture(scope="module")
def ref(tmp_path_factory) -> Path:
    """The uninterrupted warp run both tests compare with (made once)."""
    run = _warp_run(tmp_path_factory.mktemp("warp"), "ref")
    run_evolution(run)
    return run


def test_a_warp_run_resumes_to_the_result_of_an_uninterrupted_one(tmp_path, ref):
    run = _warp_run(tmp_path, "cut")
    interrupt_after_generation_1(run)
    # The CPU backends give other results: resuming there is refused, nothing changes.
    before = sorted((p.name, p.read_bytes()) for p in run.rglob("*") if p.is_file())
    with pytest.raises(RunDirError, match="evaluated on mujoco-warp"):
        run_evolution(run, execution={"backend": "threads"})
    assert sorted((p.name, p.read_bytes()) for p in run.rglob("*") if p.is_file()) == before
    run_evolution(run)
    assert_same_run(ref, run)
    rows = [json.loads(x) for x in (ref / "metrics.jsonl").read_text().splitlines()]
    assert {r["backend"] for r in rows} == {"warp"}


def test_a_warp_run_killed_mid_generation_resumes_to_the_same_result(tmp_path, ref):
    run = _warp_run(tmp_path, "killed")
    cmd = [sys.executable, "-m", "evogait.cli", "resume", str(run)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        latest = find_latest(run)
        if latest is not None and latest.name >= "s00_g000001.npz":
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (run / "best.json").exists(), "the kill came too late to test anything"
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert_same_run(ref, run)
