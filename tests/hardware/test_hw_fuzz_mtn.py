"""Property-based fuzz of `evogait import`: mutated and garbled RoboPlus Motion files.

Starting from a valid exported file, Hypothesis mutates values (huge, NaN, inf,
negative, fractional), drops, duplicates and swaps lines, adds a BOM or stray and
non-UTF-8 bytes, and truncates. Every example must end in exit 0 with a gait file
that loads, or exit 2 with exactly one stderr line and no output file; never a
traceback, a hang or a partial file.
"""

from __future__ import annotations

import time

import pytest
from hw_helpers import small_gait
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evogait.cli import main
from evogait.gait import load_gait_file
from evogait.motionfile.write import motion_export
from evogait.transfer.calibration import Calibration

SEED = motion_export(small_gait(num_timestamps=10), Calibration()).text  # 2 pages
SEED_LINES = SEED.lstrip("\ufeff").splitlines()
NUMBERS = st.sampled_from(
    ["nan", "inf", "-inf", "1e9", "1e-300", "1e308", "-1", "0", "1023", "1024", "4096",
     "1000000000", "0.5", "2.7", "7", "255", "256", "-0", "1e400", "0x10", "", "x", "1_0"]
)  # fmt: skip


@st.composite
def mutated_motion(draw: st.DrawFn) -> bytes:
    lines = list(SEED_LINES)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["value", "drop", "duplicate", "swap", "insert", "version"]))
        i = draw(st.integers(0, len(lines) - 1)) if lines else 0
        if not lines:
            break
        if kind == "value":
            parts = lines[i].split(" ")
            j = draw(st.integers(0, len(parts) - 1))
            key, sep, _ = parts[j].rpartition("=")
            parts[j] = key + sep + draw(NUMBERS)
            lines[i] = " ".join(parts)
        elif kind == "drop":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "swap":
            k = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[k] = lines[k], lines[i]
        elif kind == "insert":
            lines.insert(i, draw(st.sampled_from(["page_begin", "page_end", "=#", "", "x=1",
                                                  "step=" + " ".join(["512"] * 28)])))  # fmt: skip
        else:
            lines[i] = draw(st.sampled_from(["version=1.00", "version=1.01", "version=9"]))
    data = "\n".join(lines).encode("utf-8")
    if draw(st.booleans()):
        data = "\ufeff".encode() + data
    tail = draw(st.sampled_from([b"\n", b"\n=#\n", b"", b"  \n\t\n", b"\xff\xfe\x00junk",
                                 b"\n\x1a", b"\npage_begin\n"]))  # fmt: skip
    data += tail
    if draw(st.integers(0, 9)) == 0:  # truncate anywhere
        data = data[: draw(st.integers(0, len(data)))]
    if draw(st.integers(0, 9)) == 0:  # a byte of garbage anywhere
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.binary(min_size=1, max_size=3)) + data[at:]
    return data


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@settings(
    max_examples=200,
    derandomize=True,
    deadline=None,  # wall-clock: grows with the machine's load; the CPU time is bounded below
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=mutated_motion(), pages=st.sampled_from(["1-2", "1", "2", "1-3"]))
def test_import_of_mutated_files_is_clean_or_one_line(tmp_path_factory, capsys, data, pages):
    folder = tmp_path_factory.mktemp("fuzz")
    source, out = folder / "in.mtn", folder / "out.json"
    source.write_bytes(data)
    start = time.process_time()  # CPU time: what the import costs, whatever the load
    code = main(["import", str(source), "--pages", pages, "--out", str(out)])
    captured = capsys.readouterr()
    assert time.process_time() - start < 3.0
    assert "Traceback" not in captured.err
    if code == 0:
        gait = load_gait_file(out)  # valid, and loads
        assert 0 < gait.period_s <= 300 and gait.num_timestamps >= 1
    else:
        assert code == 2, captured.err
        (line,) = captured.err.strip().splitlines()
        assert line.startswith("evogait: error: ")
        assert not out.exists()
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["in.mtn", *(["out.json"] if code == 0 else [])]
    )  # no temp file left behind
