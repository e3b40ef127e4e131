"""Motion files read alike on LF, CRLF and CR-only line ends (issue 30, mechanism 5).

The stock fixture (tests/data/stock_typea/typea_blocks.mtn, LF) converted to each style:
``read_motion`` gives the same pages, and ``export --format mtn-set`` keeps every page
it does not write byte for byte, keeps the base's names on the 72 pages it writes, and
writes them in the base's line-end style (a CR-only base lost the written pages' names).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evogait.cli import main
from evogait.motionfile.dropin import split_pages
from evogait.motionfile.errors import MotionFileError
from evogait.motionfile.read import read_motion

BASE = Path(__file__).resolve().parents[1] / "data" / "stock_typea" / "typea_blocks.mtn"
WRITTEN = range(32, 104)
STYLES = {"LF": b"\n", "CRLF": b"\r\n", "CR": b"\r"}


def _in_style(data: bytes, eol: bytes) -> bytes:
    assert b"\r" not in data
    return data.replace(b"\n", eol)


def _pages(data: bytes) -> dict[int, bytes]:
    return {n: data[a:b] for n, (a, b, _) in enumerate(split_pages(data), start=1)}


def _outside(data: bytes) -> bytes:
    parts, pos = [], 0
    for n, (a, b, _) in enumerate(split_pages(data), start=1):
        if n in WRITTEN:
            parts.append(data[pos:a])
            pos = b
    return b"|".join([*parts, data[pos:]])


@pytest.mark.parametrize("style", STYLES)
def test_read_motion_reads_the_three_line_end_styles_alike(tmp_path, style):
    path = tmp_path / "base.mtn"
    path.write_bytes(_in_style(BASE.read_bytes(), STYLES[style]))
    want, got = read_motion(BASE), read_motion(path)
    assert len(got.pages) == len(want.pages) == 114
    assert (got.enable, got.motor_type) == (want.enable, want.motor_type)
    for a, b in zip(want.pages, got.pages, strict=True):
        assert a.name == b.name and a.compliance == b.compliance
        assert (a.next_page, a.exit_page, a.repeat, a.speed_rate) == (
            b.next_page, b.exit_page, b.repeat, b.speed_rate
        )  # fmt: skip
        assert np.array_equal(a.poses, b.poses) and np.array_equal(a.times_s, b.times_s)


@pytest.mark.parametrize("style", STYLES)
def test_stray_bytes_after_the_last_page_are_ignored_in_every_style(tmp_path, style):
    eol = STYLES[style]
    data = _in_style(BASE.read_bytes(), eol).removesuffix(b"=#").rstrip(b"\r\n")
    path = tmp_path / "base.mtn"
    path.write_bytes(data + eol + b"\x1a\xff junk \x00")  # not UTF-8, never decoded
    assert len(read_motion(path).pages) == 114
    path.write_bytes(data + eol + b"page_begin" + eol + b"name=cut" + eol)
    with pytest.raises(MotionFileError, match="missing page_end"):
        read_motion(path)


@pytest.mark.parametrize("style", STYLES)
def test_mtn_set_keeps_pages_and_names_in_every_line_end_style(tmp_path, capsys, style):
    eol = STYLES[style]
    data = _in_style(BASE.read_bytes(), eol)
    base, out = tmp_path / "base.mtn", tmp_path / "new.mtn"
    base.write_bytes(data)
    args = ["export", "--format", "mtn-set", "--base", str(base), "--out", str(out)]
    assert main(args) == 0, capsys.readouterr().err
    capsys.readouterr()
    new = out.read_bytes()
    old_pages, new_pages = _pages(data), _pages(new)
    assert len(new_pages) == len(old_pages) == 114
    for n in old_pages:
        if n not in WRITTEN:
            assert new_pages[n] == old_pages[n], n  # byte for byte
    assert _outside(new) == _outside(data)  # header, BOM, gaps and '=#' too
    # the 72 written pages keep the base's names, and every line ends in the base's style
    names, written = [p.name for p in read_motion(BASE).pages], read_motion(out)
    assert [p.name for p in written.pages] == names
    assert sum(1 for n in WRITTEN if names[n - 1]) == 36  # the even pages' F_S_L etc.
    others = {k: v for k, v in STYLES.items() if k != style and v not in eol}
    for n in WRITTEN:
        page = new_pages[n]
        assert page.count(eol) == len(written.pages[n - 1].poses) + 4
        assert not any(v in page.replace(eol, b"") for v in others.values()), n
    # the same pages as written into the LF base
    lf = tmp_path / "lf.mtn"
    assert main(["export", "--format", "mtn-set", "--base", str(BASE), "--out", str(lf)]) == 0
    capsys.readouterr()
    assert new == _in_style(lf.read_bytes(), eol)
