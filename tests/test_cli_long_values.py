"""A flag's value of 5,000 characters is refused in one short line: the message repeats
its start and says how long it is (``cli.common.shown_value``), for every numeric flag
(the one parser ``cli.common.Number``), ``drive --goal``'s two numbers and the flags
that name a robot, a preset, a steering set or ranges."""

from __future__ import annotations

import click
import pytest

from evogait.cli import main
from evogait.cli.common import Number, shown_value
from test_cli_numbers import _params, _required_args

N = 5000
LONG_VALUES = {
    "digits": "9" * N,
    "negative": "-" + "9" * (N - 1),
    "fraction": "9" * (N - 2) + ".5",
    "letters": "x" * N,
}
MAX_LINE = 200


def _one_short_line(capsys, argv: list[str]) -> str:
    capsys.readouterr()
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == "", (argv[:3], err[:300])
    assert len(lines) == 1 and lines[0].startswith("evogait: error: "), err[:300]
    assert len(lines[0]) < MAX_LINE and "Traceback" not in err, lines[0]
    return lines[0]


def _numeric_flags():
    for name, command, param in _params():
        if isinstance(param.type, Number) and isinstance(param, click.Option):
            for kind, value in LONG_VALUES.items():
                yield pytest.param(name, command, param, value, id=f"{name}{param.opts[0]}-{kind}")


@pytest.mark.parametrize(("name", "command", "param", "value"), list(_numeric_flags()))
def test_every_numeric_flag_echoes_a_long_value_shortened(
    tmp_path, capsys, name, command, param, value
):
    args = [name, *_required_args(command, str(tmp_path)), param.opts[0], value]
    line = _one_short_line(capsys, args)
    assert param.opts[0] in line and value[:20] in line
    assert f"({len(value)} characters)" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("goal", "shown"),
    [
        ("9" * N + ",1", "'" + "9" * 20),  # X of 5,000 digits
        ("1," + "9" * N, "'" + "9" * 20),  # Y
        ("1,-" + "9" * N, "-" + "9" * 20),
        ("x" * N, "'" + "x" * 20),  # not X,Y at all
        ("1,1," + "1" * N, "'1,1,111"),
    ],
)
def test_drive_goal_of_5000_characters_is_echoed_shortened(capsys, goal, shown):
    line = _one_short_line(capsys, ["drive", "--goal", goal])
    assert "--goal" in line and shown in line and "characters)" in line, line


@pytest.mark.parametrize(
    "argv",
    [
        ["drive", "--goal", "1,1", "--robot", "r" * N],
        ["drive", "--goal", "1,1", "--robot", "r" * N + ".toml"],
        ["drive", "--goal", "1,1", "--preset", "p" * N],
        ["robustness", "original", "--preset", "p" * N],
        ["drive", "--goal", "1,1", "--set", "s" * N],
        ["drive", "--goal", "1,1", "--set", "s" * N + ".toml"],
        ["drive", "--goal", "1,1", "--trials", "1", "--ranges", "q" * N],
        ["robustness", "original", "--ranges", "q" * N + ".toml"],
    ],
    ids=lambda argv: " ".join(a[:12] for a in argv),
)
def test_names_of_5000_characters_are_echoed_shortened(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    line = _one_short_line(capsys, argv)
    assert argv[-1][:20] in line, line


@pytest.mark.parametrize(
    ("value", "quote", "expected"),
    [
        ("12", True, "'12'"),
        ("12", False, "12"),
        ("x" * 38, True, "'" + "x" * 38 + "'"),  # 40 with the quotes: whole
        ("x" * 39, True, "'" + "x" * 36 + "... (39 characters)"),
        ("9" * N, False, "9" * 37 + f"... ({N} characters)"),
        (10**N, True, f"<integer of {N + 1} digits>"),
        (1.5, False, "1.5"),
    ],
    ids=range(7),
)
def test_shown_value(value, quote, expected):
    assert shown_value(value, quote=quote) == expected
