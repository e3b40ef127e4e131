"""A real local Ray cluster (head + one worker node on 127.0.0.1): a short evolution by
address, one actor killed mid-run, and the result equal to the threads backend's."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from importlib.util import find_spec
from pathlib import Path

import numpy as np
import pytest

from evogait.evolve.checkpoint import find_latest, load_checkpoint

pytestmark = pytest.mark.skipif(find_spec("ray") is None, reason="Ray is not installed")

CFG = {
    "name": "raytest",
    "population_size": 8,
    "num_elites": 2,
    "tournament_size": 3,
    "num_cycles": 1,
    "init": {"seconds_per_phase": 0.3},
    "stages": [{"mass_kg": 0.58, "generations": 4}, {"mass_kg": 1.3, "generations": 2}],
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_cli() -> str:
    exe = Path(sys.executable).with_name("ray")
    return str(exe) if exe.exists() else (shutil.which("ray") or "ray")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    port = _free_port()
    address = f"127.0.0.1:{port}"
    # Ray >= 2.61 requires token authentication on every cluster: one shared secret
    # for the nodes, the evolve subprocess and this test's own driver.
    auth = {
        "RAY_AUTH_MODE": "token",
        "RAY_AUTH_TOKEN": secrets.token_hex(32),
        "RAY_USAGE_STATS_ENABLED": "0",
    }
    saved = {k: os.environ.get(k) for k in auth}
    os.environ.update(auth)
    env = dict(os.environ)
    common = ["--num-cpus=1", "--disable-usage-stats"]
    subprocess.run(
        [_ray_cli(), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
         "--include-dashboard=false", *common],
        check=True, capture_output=True, env=env, timeout=120,
    )  # fmt: skip
    try:
        subprocess.run(
            [_ray_cli(), "start", f"--address={address}", "--node-ip-address=127.0.0.1", *common],
            check=True, capture_output=True, env=env, timeout=120,
        )  # fmt: skip
        yield address
    finally:
        subprocess.run([_ray_cli(), "stop", "--force"], capture_output=True, env=env, timeout=120)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "evogait.cli", *args]


def test_evolution_on_a_ray_cluster_survives_a_killed_actor(cluster, tmp_path):
    import ray

    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(CFG))
    ref = tmp_path / "threads"
    subprocess.run(
        _cli("evolve", str(cfg), "--out", str(ref), "--backend", "threads"),
        check=True,
        capture_output=True,
        timeout=300,
    )
    run = tmp_path / "ray"
    proc = subprocess.Popen(
        _cli("evolve", str(cfg), "--out", str(run), "--backend", "ray", "--address", cluster,
             "--workers", "2"),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    ray.init(address=cluster, namespace="evogait", log_to_driver=False)
    try:
        # Wait for the run's actors and its first checkpoint, then kill one actor's process.
        deadline = time.monotonic() + 180
        victim = None
        while time.monotonic() < deadline and victim is None:
            latest = find_latest(run) if run.exists() else None
            names = [a["name"] for a in ray.util.list_named_actors(all_namespaces=True)]
            if latest is not None and names:
                victim = ray.get_actor(sorted(names)[0], namespace="evogait")
            time.sleep(0.05)
        assert victim is not None, "the run never started on the cluster"
        pid = ray.get(victim.pid.remote())
        os.kill(pid, signal.SIGKILL)
        assert not (run / "best.json").exists(), "the kill came after the run ended"
    finally:
        ray.shutdown()
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    a, b = load_checkpoint(find_latest(ref)), load_checkpoint(find_latest(run))
    np.testing.assert_array_equal(a["population"], b["population"])
    np.testing.assert_array_equal(a["fitness"], b["fitness"])
    assert json.loads((ref / "best.json").read_text()) == json.loads(
        (run / "best.json").read_text()
    )
    rows = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert {r["backend"] for r in rows} == {"ray"}
    assert rows[-1]["worker_restarts"] >= 1  # the killed actor was replaced
