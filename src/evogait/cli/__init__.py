"""The ``evogait`` command line. Thin: parses, calls library code, prints.

The one click group ``cli`` holds the commands of ``run`` (model, simulate, evolve,
resume), ``robust`` (robustness), ``results`` (report, compare, video, plot, view),
``export`` (export, import), ``live`` (play, record, pose), ``identify`` (identify),
``front`` (front) and ``trials`` (trials). Errors
map to exit statuses here only: bad input (any ``EvogaitError``, a failed write, a bad
option) gives one line ``evogait: error: ...`` on stderr and status 2, Ctrl-C status
130; never a traceback.

May import: any evogait package; nothing imports ``cli``.
"""

from __future__ import annotations

import errno
import re
import sys
import warnings

import click

from evogait.cli import adapt as adapt_command
from evogait.cli import calibrate as calibrate_command
from evogait.cli import drive, export, front, identify, live, repertoire, results, robust, run
from evogait.cli import trials as trials_cli
from evogait.cli.common import shown_value
from evogait.errors import EvogaitError


class _Failure(click.ClickException):
    """A library error or failed write, as click reports it (one line, its exit status)."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


def _with_flags(message: str, command: click.Command | None) -> str:
    """Library messages name a parameter as `name`; the command line knows it as --name."""
    if command is None:
        return message
    flags = {p.name: p.opts[0] for p in command.params if isinstance(p, click.Option)}
    return re.sub(r"`(\w+)`", lambda m: flags.get(m[1], m[0]), message)


class _Group(click.Group):
    """The group whose invoke turns library errors into one-line click errors."""

    def invoke(self, ctx: click.Context):  # noqa: ANN201 - the command's return value
        try:
            return super().invoke(ctx)
        except EvogaitError as exc:
            command = self.get_command(ctx, ctx.invoked_subcommand or "")
            raise _Failure(_with_flags(str(exc), command), exc.exit_code) from None
        except OSError as exc:  # full disk, read-only folder, ...: the writes are atomic
            if exc.errno == errno.EPIPE:
                raise  # click's own handling: a closed pipe ends quietly
            where = f"{shown_value(str(exc.filename), quote=False)}: " if exc.filename else ""
            message = f"{where}{exc.strerror or exc}; files already written are intact"
            raise _Failure(message, 2) from None


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """evogait: evolve walking gaits for the Robotis Bioloid Premium in MuJoCo."""


for _command in (
    *run.COMMANDS,
    *robust.COMMANDS,
    *results.COMMANDS,
    *export.COMMANDS,
    *live.COMMANDS,
    *identify.COMMANDS,
    *front.COMMANDS,
    *repertoire.COMMANDS,
    *drive.COMMANDS,
    *adapt_command.COMMANDS,
    *calibrate_command.COMMANDS,
    *trials_cli.COMMANDS,
):
    cli.add_command(_command)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library warning as the command's own: one stderr line ``evogait: warning: ...``."""
    click.echo(f"evogait: warning: {message}", err=True)


LONGEST_WORD = 160
"""A run of more characters without a space in an error line (a 5,000-character value
that some message repeats whole) is cut to its start and its length."""


def _shortened(message: str) -> str:
    """``message`` with each word longer than LONGEST_WORD cut (``shown_value``)."""
    return re.sub(rf"\S{{{LONGEST_WORD + 1},}}", lambda m: shown_value(m[0], quote=False), message)


def main(argv: list[str] | None = None) -> int:
    """Entry point: runs the CLI and returns its exit status (0, 2 bad input, 130 Ctrl-C)."""
    args = sys.argv[1:] if argv is None else argv
    warnings.showwarning = _one_line_warning
    try:
        code = cli.main(args=args or ["--help"], prog_name="evogait", standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):  # Ctrl-C outside a run, playback
        click.echo("evogait: aborted", err=True)
        return 130
    except click.ClickException as exc:
        click.echo(f"evogait: error: {_shortened(exc.format_message())}", err=True)
        return 130 if exc.exit_code == 130 else 2
    return code if isinstance(code, int) else 0
