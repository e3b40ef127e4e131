"""Figures, videos and HTML reports from run directories (thesis chapter 5).

Modules: ``plots`` (matplotlib figures), ``video`` (offscreen MP4s), ``report``
(``build_report`` / ``build_comparison``), ``rundata`` (reading a run directory and
re-simulating its gaits), ``gl`` (headless OpenGL selection), ``viewer`` (interactive
viewer), ``progress`` and ``deps`` (optional packages). Heavy modules load on first
use, so importing ``evogait.viz`` is cheap and leaves ``MUJOCO_GL`` alone.

May import: ``evolve`` (run directories, checkpoints, restore), ``sim``, ``robust``,
``metrics``, ``score``, ``robot``, ``gait`` and the base (``errors``, ``outputs``,
``atomic``); never ``live``, ``cli``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "build_report": "evogait.viz.report",
    "build_comparison": "evogait.viz.compare",
    "load_run": "evogait.viz.rundata",
    "RunReadError": "evogait.viz.rundata",
    "write_video": "evogait.viz.video",
    "render_gait_video": "evogait.viz.video",
    "RenderError": "evogait.viz.gl",
}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'evogait.viz' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
