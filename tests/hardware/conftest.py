"""Fixtures of the hardware tests; shared helpers are in hw_helpers.py (importable)."""

from __future__ import annotations

import pytest
from hw_helpers import small_gait

from evogait.gait import MatrixGait


@pytest.fixture
def gait() -> MatrixGait:
    return small_gait()


@pytest.fixture
def gait_file(tmp_path, gait):
    from evogait.gait import save_gait

    return save_gait(gait, tmp_path / "small.json")
