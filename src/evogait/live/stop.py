"""Ctrl-C and SIGTERM as a stop request that playback checks between bus packets."""

from __future__ import annotations

import signal
import threading
from types import FrameType


class StopOnSignal:
    """Sets an event on SIGINT/SIGTERM while playing, so the loop stops between packets.

    Outside the main thread (where Python cannot install handlers) the event is only
    set by whoever holds it. The previous handlers come back on exit.

        with StopOnSignal() as stop:
            play_gait(bus, plan, stop=stop)
    """

    def __init__(self) -> None:
        self.event = threading.Event()
        self._previous: dict[int, object] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.event.set()

    def __enter__(self) -> threading.Event:
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self.event

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]
