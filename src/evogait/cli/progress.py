"""Progress on stderr: a live ``rich`` bar on a terminal, plain lines elsewhere.

On a terminal (``rich.console.Console(stderr=True).is_terminal``) each task is a bar
redrawn in place: what runs, the bar, done/total, a status (best, evals/s) and the ETA.
Off a terminal (a pipe, a log file, CI) the commands write the plain lines they always
wrote, one per event, without escape codes, so logs stay greppable.

The adapters turn each library's ``progress_fn`` into such output: ``evolve_progress``
(``evolve``, ``resume``, repertoire runs), ``task_progress`` (``report``, ``compare``,
``video``), ``robustness_progress`` and ``identify_progress``. Each is a context
manager: the live display stops (and the cursor comes back) however the block ends.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import click
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
)
from rich.text import Text


def _clock(seconds: float | None) -> str:
    """``m:ss`` (``h:mm:ss`` from an hour; ``-:--`` unknown)."""
    if seconds is None:
        return "-:--"
    s = max(0, round(seconds))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


class _EtaColumn(ProgressColumn):
    """The task's ``eta_s`` field where the caller knows it, else rich's estimate."""

    def render(self, task: Task) -> Text:
        eta = task.fields.get("eta_s")
        if task.finished:
            return Text(f"done in {_clock(task.finished_time)}", style="green")
        return Text(f"ETA {_clock(task.time_remaining if eta is None else eta)}", style="cyan")


class Bars:
    """Named bars on a terminal; a no-op where ``live`` is False.

    Args:
      console: where to draw; default ``Console(stderr=True)``.
    """

    def __init__(self, console: Console | None = None) -> None:
        self.console = console or Console(stderr=True)
        self.live = self.console.is_terminal
        self._progress: Progress | None = None
        self._tasks: dict[str, int] = {}

    def __enter__(self) -> Bars:
        if self.live:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(bar_width=30),
                MofNCompleteColumn(),
                TextColumn("{task.fields[status]}"),
                _EtaColumn(),
                console=self.console,
                refresh_per_second=8,
            )
            self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def show(self, key: str, description: str, done: int, total: int | None,
             status: str = "", eta_s: float | None = None) -> None:  # fmt: skip
        """Draw bar ``key`` (made on first use) at ``done`` of ``total``."""
        if self._progress is None:
            return
        task = self._tasks.get(key)
        if task is None:
            task = self._tasks[key] = self._progress.add_task(
                description, total=total, completed=done, status=status, eta_s=eta_s
            )
        self._progress.update(
            task, description=description, completed=done, total=total, status=status,
            eta_s=eta_s,
        )  # fmt: skip


def _echo(line: str) -> None:
    click.echo(line, err=True)


def generation_line(row: dict) -> str:
    """The plain line of one generation of ``evolve``/``resume`` (off a terminal)."""
    eta = row["eta_s"]
    eta_txt = f"{eta / 60:.1f} min" if eta >= 60 else f"{eta:.0f} s"
    best = _best(row)
    rate = row["evals_per_s"] or 0.0
    return (
        f"stage {row['stage']}/{row['num_stages']} ({row['mass_kg']:.2f} kg)  "
        f"gen {row['generation']:>4}  best {best}  dist {row['best_distance_m']:.3f} m  "
        f"ABS {row['best_abs_m']:.3f} m  fell {row['num_fell']:>3}  "
        f"{rate:5.1f} evals/s  [{row['done']}/{row['total']}, ETA {eta_txt}]"
    )


def _best(row: dict) -> str:
    best = "n/a" if row["best_fitness"] is None else f"{row['best_fitness']:+.3f}"
    if row.get("best_is_start"):  # search.keep_start: no candidate beat the start gait yet
        best += " (start)"
    if "start_fitness" in row:  # the stage's start gait (generation 0; robust: each)
        start = row["start_fitness"]
        best += "  start " + ("n/a" if start is None else f"{start:+.3f}")
    return best


@contextmanager
def evolve_progress(console: Console | None = None) -> Iterator[Callable[[dict], None]]:
    """``run_evolution``'s ``progress_fn``: one bar over all generations of all stages
    (stage, generation, best, QD score of a repertoire run, evals/s, ETA)."""
    with Bars(console) as bars:

        def show(row: dict) -> None:
            if not bars.live:
                _echo(generation_line(row))
                return
            status = f"best {_best(row)}"
            if "qd_score" in row:  # a repertoire run: its archive
                status += f"  QD {row['qd_score']:.3g} ({row['cells_filled']} cells)"
            status += f"  fell {row['num_fell']}  {row['evals_per_s'] or 0.0:.1f} evals/s"
            bars.show(
                "evolve",
                f"stage {row['stage']}/{row['num_stages']} ({row['mass_kg']:.2f} kg) "
                f"gen {row['generation']}",
                row["done"],
                row["total"],
                status,
                row["eta_s"],
            )

        yield show


@contextmanager
def task_progress(console: Console | None = None) -> Iterator[Callable[[str, int, int], None]]:
    """The viz library's ``progress_fn(task, done, total)``: a bar per task; off a
    terminal a line per task start, per 10 % done and at the end, with elapsed time and
    ETA."""
    state: dict = {"task": None, "last": -1.0, "t0": time.monotonic()}
    with Bars(console) as bars:

        def show(task: str, done: int, total: int) -> None:
            if bars.live:
                bars.show(task, task, done, total)
                return
            frac = done / total if total else 1.0
            new_task = task != state["task"]
            if new_task:
                state.update(task=task, last=-1.0, t0=time.monotonic())
            elapsed = time.monotonic() - state["t0"]
            eta = elapsed / frac * (1 - frac) if 0 < frac < 1 else 0.0
            if new_task or frac >= state["last"] + 0.1 or done >= total:
                _echo(
                    f"{task}: {done}/{total} ({100 * frac:3.0f} %, {elapsed:.0f} s, "
                    f"ETA {eta:.0f} s)"
                )
                state["last"] = frac
            if done >= total:
                state["task"] = None

        yield show


@contextmanager
def robustness_progress(
    console: Console | None = None,
) -> Iterator[Callable[[int, int, str], None]]:
    """``run_robustness``'s ``progress_fn(done, total, what)``: a bar of rollouts; off a
    terminal a line per rollout."""
    with Bars(console) as bars:

        def show(done: int, total: int, what: str) -> None:
            if bars.live:
                bars.show("robustness", "robustness rollouts", done, total, what)
            else:
                _echo(f"robustness: {done}/{total} rollouts ({what})")

        yield show


_RESTART = re.compile(r"restart (\d+)/(\d+): (\d+) evaluations, best (.*)$")


@contextmanager
def identify_progress(
    max_evals: int, console: Console | None = None
) -> Iterator[Callable[[str], None]]:
    """``identify``'s ``progress_fn(line)``: a bar over the restarts' evaluation budget
    (``max_evals`` each) with the best replay error so far; off a terminal the line as
    ``evogait identify: LINE``."""
    with Bars(console) as bars:

        def show(line: str) -> None:
            m = _RESTART.match(line)
            if not bars.live or m is None:
                _echo(f"evogait identify: {line}")
                return
            r, num, evals = int(m[1]), int(m[2]), int(m[3])
            done = (r - 1) * max_evals + min(evals, max_evals)
            bars.show("identify", f"identify restart {r}/{num}", done, num * max_evals,
                      f"best {m[4]}")  # fmt: skip

        yield show


__all__ = [
    "Bars",
    "evolve_progress",
    "generation_line",
    "identify_progress",
    "robustness_progress",
    "task_progress",
]
