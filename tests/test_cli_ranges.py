"""``--ranges NAME|FILE`` means the same in every command that takes it: a named set
(default, field) or a TOML/JSON file, through ``robust.config.resolve_ranges``."""

from __future__ import annotations

import json
from pathlib import Path

import click
import pytest

from evogait.cli import cli, main
from evogait.robust.config import RandomiseConfig, resolve_ranges

ROOT = Path(__file__).resolve().parents[1]
FIELD_TOML = ROOT / "experiments" / "ranges" / "field.toml"
# The least each command needs besides --ranges to read its ranges.
ARGS = {
    "drive": ["--goal", "0.3,0", "--trials", "1", "--max-time", "1"],
    "robustness": ["original", "--trials", "1", "--cycles", "1", "--sensitivity-steps", "0"],
}


def _commands_with_ranges() -> list[str]:
    ctx = click.Context(cli)
    return sorted(
        name
        for name in cli.list_commands(ctx)
        if any("--ranges" in p.opts for p in cli.get_command(ctx, name).params)
    )


def test_every_command_with_ranges_is_walked_here():
    assert _commands_with_ranges() == sorted(ARGS)


def _one_line_error(capsys, argv: list[str]) -> str:
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == "", (code, out, err)
    assert len(lines) == 1 and lines[0].startswith("evogait: error: "), err
    return lines[0]


@pytest.mark.parametrize("command", sorted(ARGS))
@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("fild", "'fild': no such ranges file, nor named ranges (default, field)"),
        ("nope.toml", "nope.toml"),
        ("x" * 5000, "no such ranges file"),
    ],
)
def test_a_bad_ranges_name_or_file_is_one_line_in_every_command(
    capsys, tmp_path, monkeypatch, command, spec, needle
):
    monkeypatch.chdir(tmp_path)
    line = _one_line_error(capsys, [command, *ARGS[command], "--ranges", spec])
    assert needle in line and len(line) < 200, line


def _drive(capsys, *ranges: str) -> dict:
    code = main(["drive", *ARGS["drive"], "--seed", "4", "--json", *ranges])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_drive_takes_named_ranges_and_files_as_robustness_does(capsys, tmp_path):
    """--ranges field is the field set (the same trial as the file it is kept equal to),
    --ranges default the defaults (the same trial as no --ranges), a file its table."""
    assert resolve_ranges("field") == resolve_ranges(FIELD_TOML) != RandomiseConfig()
    field = _drive(capsys, "--ranges", "field")
    field_file = _drive(capsys, "--ranges", str(FIELD_TOML))
    default, plain = _drive(capsys, "--ranges", "default"), _drive(capsys)
    narrow = tmp_path / "narrow.toml"
    narrow.write_text("mass_scale = [1.0, 1.0]\nfloor_friction = [0.9, 0.9]\n")
    own = _drive(capsys, "--ranges", str(narrow))
    assert (field["ranges"], default["ranges"], plain["ranges"]) == ("field", "default", "default")
    assert own["ranges"] == str(narrow)
    assert field["per_trial"] == field_file["per_trial"]
    assert default["per_trial"] == plain["per_trial"]
    assert field["per_trial"] != default["per_trial"] != own["per_trial"]


def test_drive_text_names_the_ranges(capsys):
    assert main(["drive", *ARGS["drive"], "--ranges", "field"]) == 0
    out, _ = capsys.readouterr()
    assert "on 1 random variants (field ranges) of bioloid-a" in out.splitlines()[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["drive", "--goal", "0.3,0", "--ranges", "field"], "--ranges: "),
        (["drive", "--port", "/dev/null", "--ranges", "field"], "--ranges: only in simulation"),
    ],
)
def test_drive_refuses_ranges_it_would_not_use(capsys, tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    assert needle in _one_line_error(capsys, argv)
    assert list(tmp_path.iterdir()) == []
