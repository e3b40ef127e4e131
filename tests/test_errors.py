"""The error hierarchy and its one mapping to exit statuses in ``evogait.cli``."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import evogait
from evogait.errors import EvogaitError, InputError, Interrupted, SetupError


def test_library_errors_derive_from_the_hierarchy_and_keep_their_bases():
    from evogait import outputs
    from evogait.evaluate.ray import RayUnavailableError
    from evogait.evolve.checkpoint import CheckpointError
    from evogait.evolve.config import ConfigError
    from evogait.evolve.rundir import RunDirError
    from evogait.gait import GaitFileError
    from evogait.live import errors as live_errors
    from evogait.motionfile.errors import MotionFileError
    from evogait.transfer import errors as hw
    from evogait.viz.gl import RenderError
    from evogait.viz.rundata import RunReadError

    for cls in (ConfigError, GaitFileError, RunDirError, CheckpointError, RunReadError):
        assert issubclass(cls, InputError) and issubclass(cls, ValueError)
    for cls in (RenderError, RayUnavailableError):
        assert issubclass(cls, SetupError) and issubclass(cls, RuntimeError)
    for cls in (hw.CalibrationError, hw.LimitError, MotionFileError):
        assert issubclass(cls, hw.HardwareError) and issubclass(cls, InputError)
    # Output paths follow one rule for every writer (evogait.outputs), hardware or not.
    assert issubclass(outputs.OutputExistsError, outputs.OutputError)
    assert issubclass(outputs.OutputError, InputError) and issubclass(
        outputs.OutputError, ValueError
    )
    assert issubclass(live_errors.PlaybackInterruptedError, Interrupted)
    assert (
        live_errors.PlaybackInterruptedError.exit_code == 130
        and live_errors.PortError.exit_code == 2
    )
    assert EvogaitError("one line").message == "one line"


def test_no_library_module_imports_click():
    root = Path(evogait.__file__).parent
    pattern = re.compile(r"^\s*(import click|from click)", re.MULTILINE)
    offenders = [
        str(p.relative_to(root))
        for p in root.rglob("*.py")
        if p.parent.name != "cli" and pattern.search(p.read_text(encoding="utf-8"))
    ]
    assert offenders == []


def test_missing_package_names_what_to_pip_install(monkeypatch):
    from evogait.viz import deps

    monkeypatch.setattr(deps, "find_spec", lambda name: None)
    with pytest.raises(SetupError) as info:
        deps.require(*deps.VIDEO_MODULES)
    assert str(info.value) == (
        "missing matplotlib, imageio_ffmpeg, PIL: pip install matplotlib imageio-ffmpeg pillow"
    )


def test_parameter_names_in_messages_become_the_command_flags(tmp_path, capsys):
    from evogait.cli import main

    out = tmp_path / "a.mtn"
    out.write_text("")
    assert main(["export", "original", "--format", "mtn", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"evogait: error: {out} exists; pass --force to overwrite it\n"
    )


def test_ctrl_c_during_a_run_says_how_to_resume_and_exits_130(monkeypatch, capsys):
    from evogait.cli import main
    from evogait.evolve import runner

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_evolution", interrupted)
    assert main(["resume", "some/run"]) == 130
    assert capsys.readouterr().err == "interrupted; continue with: evogait resume some/run\n"
