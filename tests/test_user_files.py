"""Every loader of a user file, whoever names it, reads through the one bounded reader.

Issue 30, mechanism 1: a file named by another file (a set's ``stock:`` base, a plan's
set, a set TOML's gait files) was read less carefully than one named on the command
line. Each entry point below gets each failing kind of input (a FIFO, a device, a
folder, an oversized file, non-UTF-8 bytes, nesting 5,000 deep, a 5,000-digit integer,
NaN, no file) and must refuse it in one line naming the file, at once (a FIFO that
blocks is unblocked after a few seconds, and the test fails on the time). Through the
real CLI in a subprocess (a timeout and a memory limit, so that a hang or an unbounded
read fails rather than blocks): exit status 2, one stderr line, no traceback, before
any serial port is opened.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from evogait.balance.config import gait_balance, load_balance
from evogait.errors import InputError
from evogait.evolve.config import load_config
from evogait.gait import load_gait, load_gait_file
from evogait.live.steering import parse_keys
from evogait.motionfile.dropin import motion_set
from evogait.motionfile.read import read_motion
from evogait.recording import load_recording
from evogait.robot.file import load_robot_file
from evogait.robust.config import load_ranges
from evogait.steer import builtin_set, load_set
from evogait.steer.plan import compile_plan, load_plan
from evogait.transfer.calibration import CalibrationError, calibration_from_dict, load_calibration

BASE = Path(__file__).resolve().parent / "data" / "stock_typea" / "typea_blocks.mtn"
HUGE = "9" * 5000
DEEP = 5000
BLOCK_S = 3.0
"""A FIFO a loader still waits on after this long gets a writer (and so EOF)."""


# ------------------------------------------------------------------ hostile files
def _text_kind(kind: str, fmt: str) -> bytes:
    if fmt == "json":
        return {
            "deep": ("[" * DEEP + "]" * DEEP).encode(),
            "bigint": b'{"x": ' + HUGE.encode() + b"}",
            "nan": b'{"x": NaN}',
            "non_utf8": b'{"x": "\xff\xfe"}',
        }[kind]
    return {
        "deep": ("x = " + "[" * DEEP + "]" * DEEP + "\n").encode(),
        "bigint": ("x = " + HUGE + "\n").encode(),
        "non_utf8": b'x = "\xff\xfe"\n',
    }[kind]


def make_leaf(kind: str, fmt: str, folder: Path) -> Path:
    """A file of ``kind`` under a name ending in .json, .toml or .mtn (``fmt``)."""
    path = folder / f"leaf.{fmt}"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "device":
        path.symlink_to("/dev/null")  # a character device (reading /dev/null ends at once)
    elif kind == "oversized":
        with open(path, "wb") as f:
            f.truncate(300 * 1024 * 1024)  # sparse: no disk, over every loader's bound
    elif kind == "non_utf8" and fmt == "mtn":
        data = BASE.read_bytes()
        path.write_bytes(data[:200] + b"\xff" + data[200:])
    elif kind != "missing":
        path.write_bytes(_text_kind(kind, fmt))
    return path


NEEDLES = {
    "fifo": "not a regular file (a FIFO)",
    "folder": "not a regular file (a folder)",
    "device": "not a regular file (a character device)",
    "oversized": "bytes",
    "non_utf8": "UTF-8",
    "deep": "nested too deeply",
    "bigint": "4300 digits",
    "nan": None,  # refused, in the loader's own words
    "missing": None,
}
KINDS = {
    "json": list(NEEDLES),
    "toml": [k for k in NEEDLES if k != "nan"],
    "mtn": ["fifo", "folder", "device", "oversized", "non_utf8", "missing"],
}


@contextlib.contextmanager
def unblocked(path: Path) -> Iterator[None]:
    """Gives a FIFO at ``path`` a writer after BLOCK_S, so that a reader blocked on it
    returns (then fails the test on its time) instead of hanging the test run."""
    done = threading.Event()

    def release() -> None:
        if done.wait(BLOCK_S):
            return
        while not done.is_set():
            with contextlib.suppress(OSError):
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
            done.wait(0.05)

    thread = threading.Thread(target=release, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


# ------------------------------------------------------------------ entry points
def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _set_with_base(leaf: Path, d: Path) -> object:
    return load_set(_write(d / "set.toml", f'base = "stock:{leaf.name}"\n'))


def _set_with_gait(leaf: Path, d: Path) -> object:
    return load_set(_write(d / "set.toml", f'[gaits]\nforward = "{leaf.name}"\n'))


def _plan(d: Path, head: str, gait: str = "forward") -> Path:
    return _write(d / "plan.toml", f'{head}\n[[steps]]\ngait = "{gait}"\ncycles = 1\n')


def _plan_with_set(leaf: Path, d: Path) -> object:
    return compile_plan(load_plan(_plan(d, f'set = "{leaf.name}"')))


def _plan_with_set_base(leaf: Path, d: Path) -> object:
    _write(d / "set.toml", f'base = "stock:{leaf.name}"\n')
    return compile_plan(load_plan(_plan(d, 'set = "set.toml"')))


def _plan_with_stock_set(leaf: Path, d: Path) -> object:
    return compile_plan(load_plan(_plan(d, f'set = "stock:{leaf.name}"')))


def _plan_with_gait(leaf: Path, d: Path) -> object:
    return compile_plan(load_plan(_plan(d, "", gait=leaf.name)))


ENTRIES: dict[str, tuple[str, Callable[[Path, Path], object]]] = {
    "gait file": ("json", lambda leaf, d: load_gait_file(leaf)),
    "gait spec": ("json", lambda leaf, d: load_gait(str(leaf))),
    # a gait's meta.balance is read before the gait (a parse error is the gait's to say)
    "gait's balance": ("json", lambda leaf, d: (gait_balance(str(leaf)), load_gait(str(leaf)))),
    "robot file": ("toml", lambda leaf, d: load_robot_file(leaf)),
    "config TOML": ("toml", lambda leaf, d: load_config(leaf)),
    "config JSON": ("json", lambda leaf, d: load_config(leaf)),
    "ranges TOML": ("toml", lambda leaf, d: load_ranges(leaf)),
    "ranges JSON": ("json", lambda leaf, d: load_ranges(leaf)),
    "balance TOML": ("toml", lambda leaf, d: load_balance(leaf)),
    "balance JSON": ("json", lambda leaf, d: load_balance(leaf)),
    "calibration": ("json", lambda leaf, d: load_calibration(leaf)),
    "recording": ("json", lambda leaf, d: load_recording(leaf)),
    "plan": ("toml", lambda leaf, d: load_plan(leaf)),
    "set TOML": ("toml", lambda leaf, d: load_set(leaf)),
    "motion file": ("mtn", lambda leaf, d: read_motion(leaf)),
    "stock:FILE set": ("mtn", lambda leaf, d: load_set(f"stock:{leaf}")),
    "mtn-set base": (
        "mtn",
        lambda leaf, d: motion_set(leaf, builtin_set(), load_calibration(None)),
    ),
    # named by another file
    "set TOML's base": ("mtn", _set_with_base),
    "set TOML's gait": ("json", _set_with_gait),
    "plan's set": ("toml", _plan_with_set),
    "plan's set's base": ("mtn", _plan_with_set_base),
    "plan's stock set": ("mtn", _plan_with_stock_set),
    "plan's gait": ("json", _plan_with_gait),
}
CASES = [(entry, kind) for entry, (fmt, _) in ENTRIES.items() for kind in KINDS[ENTRIES[entry][0]]]


@pytest.mark.parametrize(("entry", "kind"), CASES, ids=[f"{e}-{k}" for e, k in CASES])
def test_every_loader_refuses_every_unreadable_kind_in_one_line(tmp_path, entry, kind):
    fmt, load = ENTRIES[entry]
    leaf = make_leaf(kind, fmt, tmp_path)
    start = time.monotonic()
    with unblocked(leaf), pytest.raises(InputError) as info:
        load(leaf, tmp_path)
    elapsed = time.monotonic() - start
    message = str(info.value)
    assert elapsed < BLOCK_S, f"{entry} waited {elapsed:.1f} s on a {kind}"
    assert "\n" not in message and len(message) < 600, message[:300]
    assert leaf.name in message, message
    needle = NEEDLES[kind]
    assert needle is None or needle in message, message


# ------------------------------------------------------------- calibration keys
@pytest.mark.parametrize(
    "key", ["²", "٣", "１", "١٣", "1" * 5000, "+1", " 1", "1.0", "0x1", "", "13 "]
)
def test_a_calibration_servo_key_is_ascii_digits_or_one_line(tmp_path, key):
    document = {"format": "evogait-calibration", "servos": {key: {"sign": 1}}}
    with pytest.raises(CalibrationError) as info:
        calibration_from_dict(document, "cal.json")
    message = str(info.value)
    assert "\n" not in message and len(message) < 300 and "servos key" in message, message
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(document))
    with pytest.raises(CalibrationError, match="servos key"):
        load_calibration(path)


def test_ascii_servo_keys_still_load():
    document = {"format": "evogait-calibration", "servos": {"13": {"offset": 515}, "07": {}}}
    cal = calibration_from_dict(document, "cal.json")
    assert cal.offset[cal.spec.index([13])[0]] == 515


# ------------------------------------------------------------------ key scripts
@pytest.mark.parametrize("script", ["up*" + HUGE, "up*" + "9" * 7, "up*٣", "up*²", "left*１"])
def test_a_key_script_repeat_count_is_bounded_ascii_or_one_line(script):
    with pytest.raises(InputError) as info:
        parse_keys(script)
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


def test_key_scripts_still_parse():
    assert len(parse_keys("up*4,left*02,none")) == 7


# ------------------------------------------------------------- the depth bound
def test_depth_is_bounded_before_parsing_and_counts_only_structure():
    from evogait.userfile import MAX_DEPTH, parse_json, parse_toml

    ok, deep = MAX_DEPTH, MAX_DEPTH + 1
    assert parse_json("[" * ok + "]" * ok, "f")
    for text in ("[" * deep + "]" * deep, '{"a": ' * deep + "1" + "}" * deep):
        with pytest.raises(InputError, match="nested too deeply"):
            parse_json(text, "f")
    # brackets inside strings and comments are not nesting
    brackets = "[{" * 200
    assert parse_json(json.dumps({"name": brackets}), "f") == {"name": brackets}
    toml = f"a = '{brackets}'\nb = \"{brackets}\"\nc = '''{brackets}'''\n# {brackets}\n"
    assert parse_toml(toml, "f")["c"] == brackets
    with pytest.raises(InputError, match="nested too deeply"):
        parse_toml("x = " + "[" * deep + "]" * deep, "f")
    # dotted keys and headers nest without brackets: checked on the parsed tables
    with pytest.raises(InputError, match="nested too deeply"):
        parse_toml("a" + ".a" * deep + " = 1\n", "f")
    with pytest.raises(InputError, match="nested too deeply"):
        parse_toml("[" + ".".join(["a"] * deep) + "]\n", "f")


def test_a_file_swapped_for_a_fifo_is_never_opened_blocking(tmp_path):
    """The reader's open is non-blocking: even a FIFO that passes no stat check (here
    read through a path the stat saw as a FIFO) never blocks."""
    from evogait.userfile import read_bytes

    fifo = tmp_path / "f.json"
    os.mkfifo(fifo)
    start = time.monotonic()
    with unblocked(fifo), pytest.raises(InputError, match="FIFO"):
        read_bytes(fifo, "file", 100)
    assert time.monotonic() - start < BLOCK_S


# ------------------------------------------------------------------ the real CLI
def _limit_memory() -> None:
    cap = 3 * 1024**3  # an unbounded read of /dev/zero fails here instead of swapping
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


def evogait(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "evogait.cli", *args],
        capture_output=True,
        text=True,
        timeout=40,
        cwd=cwd,
        preexec_fn=_limit_memory,
    )


def _cli_cases(d: Path) -> dict[str, tuple[list[str], str]]:
    """name -> (arguments, the file the one line must name)."""
    fifo = d / "fifo.mtn"
    os.mkfifo(fifo)
    zero = d / "zero.json"
    zero.symlink_to("/dev/zero")
    _write(d / "set.toml", 'base = "stock:fifo.mtn"\n')
    _write(d / "plan.toml", 'set = "stock:fifo.mtn"\n[[steps]]\ngait = "forward"\ncycles = 1\n')
    _write(d / "deep.toml", "x = " + "[" * DEEP + "]" * DEEP + "\n")
    _write(d / "big.toml", "speed_cap = " + HUGE + '\n[[steps]]\ngait = "fast"\ncycles = 1\n')
    _write(d / "deep.json", "[" * DEEP + "]" * DEEP)
    _write(d / "sup.json", json.dumps({"format": "evogait-calibration", "servos": {"²": {}}}))
    out = str(d / "new.mtn")
    mtn_set = ["export", "--format", "mtn-set", "--out", out]
    port = ["drive", "--port", str(d / "no-such-port"), "--keys", "up*2"]
    return {
        "export --base FIFO": ([*mtn_set, "--base", str(fifo)], "fifo.mtn"),
        "export --set stock:FIFO": ([*mtn_set, "--base", str(BASE), "--set", "stock:fifo.mtn"],
                                    "fifo.mtn"),
        "export --set TOML with a FIFO base": (
            [*mtn_set, "--base", str(BASE), "--set", "set.toml"], "fifo.mtn"),
        "export --calibration /dev/zero": (
            [*mtn_set, "--base", str(BASE), "--calibration", "zero.json"], "zero.json"),
        "export --calibration deep": (
            [*mtn_set, "--base", str(BASE), "--calibration", "deep.json"], "deep.json"),
        "import FIFO": (["import", "fifo.mtn", "--pages", "36-39", "--out", "g.json"],
                        "fifo.mtn"),
        "simulate --plan with a FIFO set": (["simulate", "--plan", "plan.toml"], "fifo.mtn"),
        "simulate --plan deep": (["simulate", "--plan", "deep.toml"], "deep.toml"),
        "simulate --plan 5000 digits": (["simulate", "--plan", "big.toml"], "big.toml"),
        "drive --port, stock:FIFO set": ([*port, "--set", "stock:fifo.mtn"], "fifo.mtn"),
        "drive --port, set TOML with a FIFO base": ([*port, "--set", "set.toml"], "fifo.mtn"),
        "drive --port, calibration /dev/zero": ([*port, "--calibration", "zero.json"],
                                                "zero.json"),
        "drive --port, calibration key ²": ([*port, "--calibration", "sup.json"], "sup.json"),
        "drive --port, 5000-digit repeat": (
            ["drive", "--port", str(d / "no-such-port"), "--keys", "up*" + HUGE], "key script"),
    }  # fmt: skip


CLI_NAMES = [
    "export --base FIFO",
    "export --set stock:FIFO",
    "export --set TOML with a FIFO base",
    "export --calibration /dev/zero",
    "export --calibration deep",
    "import FIFO",
    "simulate --plan with a FIFO set",
    "simulate --plan deep",
    "simulate --plan 5000 digits",
    "drive --port, stock:FIFO set",
    "drive --port, set TOML with a FIFO base",
    "drive --port, calibration /dev/zero",
    "drive --port, calibration key ²",
    "drive --port, 5000-digit repeat",
]


@pytest.mark.parametrize("name", CLI_NAMES)
def test_the_cli_refuses_in_one_line_exit_2_without_blocking(tmp_path, name):
    args, named = _cli_cases(tmp_path)[name]
    out = evogait(*args, cwd=tmp_path)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2, out.stderr[-2000:]
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr[-2000:]
    assert lines[0].startswith("evogait: error: ") and named in lines[0], lines[0]
    assert "no-such-port" not in lines[0]  # refused before the port was opened
    assert not (tmp_path / "new.mtn").exists() and not (tmp_path / "g.json").exists()
