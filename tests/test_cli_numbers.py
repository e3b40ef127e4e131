"""Every numeric flag of every command goes through one parser (cli.common.Number),
which refuses NaN, infinities, fractions for whole numbers and values out of bounds with
one stderr line and exit status 2, before the command does any work."""

from __future__ import annotations

import click
import pytest

from evogait.cli import cli, main
from evogait.cli.common import Number

CLICK_NUMBERS = (click.types.FloatParamType, click.types.IntParamType, click.types._NumberRangeBase)


def _params():
    for name, command in sorted(cli.commands.items()):
        for param in command.params:
            yield name, command, param


def test_no_flag_uses_clicks_own_number_types():
    # click's float and FloatRange accept 'nan' (and NaN passes every range check).
    offenders = [
        f"{name} {param.opts[0]}"
        for name, _, param in _params()
        if isinstance(param.type, CLICK_NUMBERS)
    ]
    assert offenders == []
    numeric = [p for _, _, p in _params() if isinstance(p.type, Number)]
    assert len(numeric) >= 25  # every command's numeric flags, as listed in the README


def _required_args(command: click.Command, tmp: str) -> list[str]:
    """The least a command line needs to get past click to the flag under test."""
    args: list[str] = []
    for param in command.params:
        if isinstance(param, click.Argument) and param.required:
            args.append("original")
        elif isinstance(param, click.Option) and param.required:
            choice = param.type.choices[0] if isinstance(param.type, click.Choice) else None
            value = choice or (f"{tmp}/out.json" if param.name == "out" else "/dev/null-evogait")
            args += [param.opts[0], str(value)]
    return args


def _cases():
    for name, command, param in _params():
        if not isinstance(param.type, Number) or not isinstance(param, click.Option):
            continue
        bad = ["nan", "NaN", "inf", "-inf", "1e999", "abc", ""]
        if param.type.kind is int:
            bad += ["1.5", "1e3", "9" * 400]
        if param.type.lo is not None:
            bad.append(str(param.type.lo - 1))
        if param.type.hi is not None:
            bad.append(str(param.type.hi + 1))
        for value in bad:
            yield pytest.param(name, command, param, value, id=f"{name}{param.opts[0]}={value[:8]}")


@pytest.mark.parametrize(("name", "command", "param", "value"), list(_cases()))
def test_every_numeric_flag_refuses_non_numbers_and_out_of_bounds(
    tmp_path, capsys, name, command, param, value
):
    args = [name, *_required_args(command, str(tmp_path)), param.opts[0], value]
    capsys.readouterr()
    code = main(args)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, (args, err)
    assert len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    assert param.opts[0] in lines[0] and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written: refused before any work


@pytest.mark.parametrize(
    ("kind", "lo", "hi", "text", "expected"),
    [
        (float, 1.0, 255.0, "1", 1.0),
        (float, 1.0, 255.0, "255", 255.0),
        (float, None, None, "-1e300", -1e300),
        (int, 0, None, "0", 0),
        (int, 0, 2**63 - 1, str(2**63 - 1), 2**63 - 1),
        (int, None, None, " 42 ", 42),
    ],
)
def test_number_accepts_its_bounds_exactly(kind, lo, hi, text, expected):
    value = Number(kind, lo, hi).convert(text, None, None)
    assert value == expected and type(value) is kind


def test_flag_bounds_are_the_librarys():
    # The CLI does not import the modules that hold these bounds (they load MuJoCo).
    from evogait.robust.robustness import MAX_SWEEP_STEPS, MAX_TRIALS
    from evogait.viz.robustness import MAX_REPORT_TRIALS

    def bound(command: str, flag: str) -> float | None:
        (param,) = [p for p in cli.commands[command].params if flag in p.opts]
        return param.type.hi

    assert bound("robustness", "--trials") == MAX_TRIALS
    assert bound("robustness", "--sensitivity-steps") == MAX_SWEEP_STEPS
    assert bound("report", "--robustness") == MAX_REPORT_TRIALS
