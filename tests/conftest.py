"""Session-wide test setup."""

from __future__ import annotations

import os

# MuJoCo fixes its OpenGL backend when it is first imported, and test modules import it
# while being collected: choose headless EGL before any of them (the viz tests render).
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")
