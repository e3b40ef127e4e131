"""The user documentation names no folder of the machine it was written on (a temporary
folder, a checkout, a home directory): a reader's paths are relative or their own."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(tmp|work|root|home|var/tmp)(/|\b)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_page_names_a_folder_of_this_machine(page):
    hits = [
        f"{page.name}:{n}: {line.strip()[:80]}"
        for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1)
        if MACHINE_PATH.search(line)
    ]
    assert hits == []


@pytest.mark.parametrize(
    ("text", "found"),
    [
        ("scripts in /tmp/warptest", True),
        ("lived in /tmp on the machine", True),
        ("the same as /work/main/.venv.", True),
        ("/root/.cache/warp", True),
        ("~/.cache/warp/1.20.1", False),
        ("tests/data/stock_typea/typea_loops.mtn", False),
        ("RUN_DIR/tmp/x and ./work/out", False),
        ("/sys/bus/usb-serial/devices/ttyUSB0/latency_timer, /dev/ttyUSB0", False),
    ],
)
def test_the_pattern(text, found):
    assert bool(MACHINE_PATH.search(text)) == found
