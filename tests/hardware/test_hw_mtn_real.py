"""Motion files as other people's RoboPlus installs write them (fact sheet section 7),
the strictness that protects the robot, and extreme inputs through the real CLI."""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hw_helpers import small_gait
from test_hw_mtn import HAND_WRITTEN

from evogait.cli import main
from evogait.gait import load_gait_file, save_gait

CLEAN = HAND_WRITTEN.encode("utf-8")  # version 1.01, BOM, '=#'
VARIANTS = {
    "1.00 without =#, ending in blanks": HAND_WRITTEN.replace("version=1.01", "version=1.00")
    .replace("=#\n", "   \n\n\t\n")
    .encode(),
    "stray bytes after the last page_end": CLEAN + b"\x1a\xff\xfe garbage \x00\x80=#=#\r\n",
    "no BOM, CRLF line ends": HAND_WRITTEN.lstrip("\ufeff").replace("\n", "\r\n").encode(),
    "1.00, no =#, stray text": HAND_WRITTEN.replace("version=1.01", "version=1.00")
    .replace("=#\n", "")
    .encode()
    + b"\xc3(junk",
}


def _import(tmp_path: Path, data: bytes, name: str, capsys, *extra: str):
    source = tmp_path / f"{name}.mtn"
    source.write_bytes(data)
    out = tmp_path / f"{name}.json"
    code = main(["import", str(source), "--pages", "1-2", "--out", str(out), *extra])
    return code, out, capsys.readouterr().err


@pytest.mark.parametrize("variant", VARIANTS)
def test_real_file_variants_import_to_the_same_gait_as_their_clean_twin(tmp_path, capsys, variant):
    code, clean_out, err = _import(tmp_path, CLEAN, "clean", capsys)
    assert code == 0, err
    code, out, err = _import(tmp_path, VARIANTS[variant], "variant", capsys)
    assert code == 0, err
    clean, other = json.loads(clean_out.read_text()), json.loads(out.read_text())
    clean["meta"].pop("source"), other["meta"].pop("source")
    assert other == clean
    gait = load_gait_file(out)
    assert gait.period_s == pytest.approx(0.36) and gait.motor_ids == (13,)
    assert gait.table[0, 0] == 400 and gait.table[0, 20] == 480


def _replace(old: str, new: str) -> bytes:
    assert old in HAND_WRITTEN
    return HAND_WRITTEN.replace(old, new).encode()


STEP = HAND_WRITTEN.splitlines()[8]
STRICT = {
    "8 steps in a page": (
        _replace(STEP, "\n".join([STEP] * 8)),
        "line 16: more than 7 steps in one page",
    ),
    "link to a missing page": (_replace("play_param=2 0 1", "play_param=7 0 1"), "next page 7"),
    "link beyond 255": (_replace("play_param=2 0 1", "play_param=300 0 1"), "page number 0..255"),
    "goal 1024": (_replace("step=0 235", "step=0 1024"), "goal position 1024 of ID 1"),
    "negative goal": (_replace("step=0 235", "step=0 -5"), "outside 0..1023"),
    "nan goal": (_replace("step=0 235", "step=0 nan"), "NaN or infinite"),
    "truncated in a page": (HAND_WRITTEN.split("page_end")[0].encode(), "ends inside a page"),
    "truncated after page_end": (
        CLEAN.replace(b"\npage_end\n=#", b""),
        "ends inside a page",
    ),
    "version 2.0": (_replace("version=1.01", "version=2.0"), "unsupported version '2.0'"),
    "not UTF-8 inside a page": (
        _replace("name=Test A", "name=Test A").replace(b"Test A", b"Test \xff"),
        "not UTF-8 text: byte 0xff",
    ),
    "binary": (bytes(range(256)) * 64, "not UTF-8 text"),
    "1e9 s step time": (_replace("0.000 0.160", "0.000 1e9"), "play time 1e+09 s is outside"),
    "speed rate 1e-300": (_replace("2 0 1 2.0 32", "2 0 1 1e-300 32"), "speed rate 1e-300"),
    "repeat 10**9": (_replace("0 0 2 1.0 32", "0 0 1000000000 1.0 32"), "repeat count"),
    "an hour's loop": (
        _replace("0 0 2 1.0 32", "0 0 255 0.01 32").replace(b"0.000 0.040", b"0.000 60"),
        "a motion must last 0.008..300 s",
    ),
}


@pytest.mark.parametrize("case", STRICT)
def test_what_protects_the_robot_stays_strict(tmp_path, capsys, case):
    data, needle = STRICT[case]
    start = time.process_time()  # CPU time: what the refusal costs, whatever the load
    code, out, err = _import(tmp_path, data, "bad", capsys)
    assert time.process_time() - start < 1.0
    assert code == 2, err
    (line,) = err.strip().splitlines()
    assert line.startswith("evogait: error: ") and needle in line, line
    assert not out.exists()


def test_import_step_ms_is_bounded(tmp_path, capsys):
    code, out, err = _import(tmp_path, CLEAN, "tiny", capsys, "--step-ms", "1e-9")
    assert code == 2 and "raise --step-ms" in err and not out.exists()
    code, out, err = _import(tmp_path, CLEAN, "nan", capsys, "--step-ms", "nan")
    assert code == 2 and "'nan' is not a finite number" in err and "--step-ms" in err


def _cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "evogait.cli", *args],
        capture_output=True,
        text=True,
        timeout=20,
        **kwargs,
    )


def _one_line_exit_2(done: subprocess.CompletedProcess, needle: str) -> None:
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("evogait: error: ") and needle in line, line
    assert "Traceback" not in done.stderr


def test_extreme_inputs_through_the_real_cli(tmp_path, gait_file):
    """Separate processes, as a user runs them: exit 2, one line, within a second."""
    cases = []
    for name in ("1e9 s step time", "speed rate 1e-300", "repeat 10**9", "binary"):
        source = tmp_path / f"{len(cases)}.mtn"
        source.write_bytes(STRICT[name][0])
        cases.append(
            (["import", str(source), "--pages", "1-2", "--out", str(tmp_path / "g.json")],
             STRICT[name][1])
        )  # fmt: skip
    missing = tmp_path / "no" / "such"
    clean = tmp_path / "clean.mtn"
    clean.write_bytes(CLEAN)
    cases += [
        (["export", str(gait_file), "--format", "mtn", "--out", str(missing / "a.mtn")],
         "does not exist"),
        (["export", str(gait_file), "--format", "cm530-c", "--out", str(missing / "fw")],
         "does not exist"),
        (["import", str(clean), "--pages", "1-2", "--out", str(missing / "g.json")],
         "does not exist"),
        (["export", str(gait_file), "--format", "mtn", "--steps", str(10**9),
          "--out", str(tmp_path / "b.mtn")], "'--steps': 1000000000 is outside"),
        (["export", str(gait_file), "--format", "cm530-c", "--step-ms", "1e-9",
          "--out", str(tmp_path / "fw")], "raise --step-ms"),
    ]  # fmt: skip
    for args, needle in cases:
        start = _children_cpu_s()
        done = _cli(*args)
        elapsed = _children_cpu_s() - start
        _one_line_exit_2(done, needle)
        assert elapsed < 1.0 + _startup_s(), (args, elapsed)
    assert not missing.parent.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["0.mtn", "1.mtn", "2.mtn", "3.mtn", "clean.mtn", gait_file.name]
    )


_STARTUP: list[float] = []


def _children_cpu_s() -> float:
    """CPU seconds used by this process' finished children: unlike wall-clock time, it
    does not grow when other jobs load the machine."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _startup_s() -> float:
    """CPU time the interpreter and evogait take to start here (not part of the budget)."""
    if not _STARTUP:
        start = _children_cpu_s()
        subprocess.run([sys.executable, "-c", "import evogait.cli"], check=True, timeout=60)
        _STARTUP.append(_children_cpu_s() - start)
    return _STARTUP[0]


def _limit_file_size(num_bytes: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (num_bytes, num_bytes))

    return apply


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_FSIZE semantics are Linux's")
def test_a_write_that_fails_midway_leaves_no_partial_file(tmp_path, gait_file):
    """The kernel refuses the write past 1 kB (EFBIG, as a full disk refuses with
    ENOSPC): one line, exit 2, and no file or temp file left behind."""
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    clean = tmp_path / "clean.mtn"
    clean.write_bytes(CLEAN)
    for args in (
        ["export", str(gait_file), "--format", "mtn", "--out", str(out_dir / "a.mtn")],
        ["export", str(gait_file), "--format", "cm530-c", "--out", str(out_dir / "fw")],
        ["import", str(clean), "--pages", "1-2", "--out", str(out_dir / "g.json")],
    ):
        done = _cli(*args, preexec_fn=_limit_file_size(1024))
        _one_line_exit_2(done, "cannot write")
        assert list(out_dir.iterdir()) == [], args


TMPFS_OK = (
    sys.platform == "linux"
    and shutil.which("unshare") is not None
    and subprocess.run(
        ["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=16k tmpfs /mnt"],
        capture_output=True,
    ).returncode
    == 0
)


@pytest.mark.skipif(not TMPFS_OK, reason="cannot mount a private tmpfs (unshare -rm) here")
@pytest.mark.parametrize(("options", "needle"), [("size=16k", "No space left on device"),
                                                  ("ro", "Read-only file system")])  # fmt: skip
def test_full_and_read_only_disks(tmp_path, options, needle):
    """A real 16 kB tmpfs (and a read-only one) in a private mount namespace."""
    big = tmp_path / "big.json"
    save_gait(small_gait(num_timestamps=400, period_s=4.0), big)
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    script = (
        f"mount -t tmpfs -o {options} tmpfs {mnt} && "
        f"{sys.executable} -m evogait.cli export {big} --format mtn --out {mnt}/a.mtn; "
        f"echo rc=$?; ls -A {mnt}"
    )
    done = subprocess.run(
        ["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True, timeout=30,
        env={**os.environ},
    )  # fmt: skip
    assert done.stdout.strip().splitlines() == ["rc=2"], done.stdout + done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("evogait: error: ") and needle in line, line
