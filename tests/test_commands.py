"""Every command's --help: each flag explained with its default, the defaults those of the configs the command
builds, and the parsers built without loading the library."""

import argparse
import importlib
import re
import subprocess
import sys

import pytest

from hexdrake.commands import compare as compare_command
from hexdrake.commands import hexapod as hexapod_command

PARSED = ["walk", "train", "evaluate", "attribute", "findings", "experiment", "rl", "terrain"]
#: Every command module; compare and hexapod build their parser inside main.
ALL = [*PARSED, "compare", "hexapod"]


def _parser(name: str) -> argparse.ArgumentParser:
    return importlib.import_module(f"hexdrake.commands.{name}").make_parser()


def _help_of(parser: argparse.ArgumentParser) -> dict[str, str]:
    return {
        a.option_strings[-1] if a.option_strings else a.dest: a.help or ""
        for a in parser._actions
        if not isinstance(a, argparse._HelpAction)
    }


def _default_shown(help_text: str) -> str:
    found = re.search(r"\(default:? ([^)]+)\)", help_text) or re.search(r"default:? ([^;)]+)", help_text)
    assert found, help_text
    return found.group(1).strip()


@pytest.mark.parametrize("name", PARSED)
def test_every_flag_has_a_help_text_that_names_its_default(name):
    for flag, text in _help_of(_parser(name)).items():
        assert text, f"{name} {flag}: no help text"
        if not flag.startswith("-"):
            continue  # a positional argument has no default
        assert "default" in text or "required" in text, f"{name} {flag}: {text!r} names no default"


def test_the_walk_flags_show_walkconfigs_defaults():
    from hexdrake.simulation.diagram import WalkConfig

    config = WalkConfig()
    shown = {
        flag: _default_shown(text)
        for flag, text in _help_of(_parser("walk")).items()
        if flag
        in (
            "--terrain",
            "--seed",
            "--command",
            "--speed",
            "--feedback",
            "--seconds",
            "--physics",
            "--policy",
            "--start",
        )
    }
    assert shown == {
        "--terrain": config.terrain,
        "--seed": str(config.seed),
        "--command": config.command,
        "--speed": f"{config.generator.speed:g}",
        "--feedback": config.generator.feedback,
        "--seconds": f"{config.seconds:g}",
        "--physics": config.physics.engine,
        "--policy": config.policy,
        "--start": config.start,
    }


def test_the_train_flags_show_trainconfigs_defaults():
    from hexdrake.learning.config import TrainConfig

    config = TrainConfig()
    shown = {flag: _default_shown(text) for flag, text in _help_of(_parser("train")).items()}
    assert {
        k: shown[k]
        for k in (
            "--policy",
            "--terrain",
            "--seconds",
            "--physics",
            "--search-seed",
            "--terrain-seeds",
            "--generations",
            "--population",
            "--evals",
            "--workers",
            "--backend",
        )
    } == {
        "--policy": config.walk.policy,
        "--terrain": config.walk.terrain,
        "--seconds": f"{config.walk.seconds:g}",
        "--physics": config.walk.physics.engine,
        "--search-seed": str(config.search_seed),
        "--terrain-seeds": " ".join(map(str, config.terrain_seeds)),
        "--generations": str(config.generations),
        "--population": str(config.population),
        "--evals": str(config.evals),
        "--workers": str(config.workers),
        "--backend": config.backend,
    }


def test_the_evaluate_flags_show_the_grids_defaults():
    from hexdrake.experiment.grid import DEFAULT_PARAMS_DIR, EvaluationConfig

    config = EvaluationConfig()
    shown = {flag: _default_shown(text) for flag, text in _help_of(_parser("evaluate")).items()}
    assert shown["--params-dir"] == str(DEFAULT_PARAMS_DIR)
    assert (shown["--seeds"], shown["--evals"], shown["--seconds"], shown["--workers"]) == (
        str(config.seeds),
        str(config.evals),
        f"{config.seconds:g}",
        str(config.workers),
    )
    assert shown["--speed-sweep"].split(";")[0] == " ".join(f"{v:g}" for v in config.speed_sweep)


def test_the_commands_parse_without_loading_drake_numba_or_nevergrad():
    probe = (
        "import sys, importlib\n"
        f"for name in {ALL!r}:\n"
        "    module = importlib.import_module(f'hexdrake.commands.{name}')\n"
        "    getattr(module, 'make_parser', None) and module.make_parser()\n"
        "heavy = sorted(m for m in ('pydrake', 'numba', 'nevergrad', 'trimesh', 'opensimplex', 'scipy', 'torch')"
        " if m in sys.modules)\n"
        "print(heavy)"
    )
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def _help_text(module, capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        module.main(["--help"])
    assert stop.value.code == 0
    return capsys.readouterr().out


def test_the_compare_flags_each_name_a_default(capsys):
    options = _help_text(compare_command, capsys).split("options:", 1)[1]
    entries = [e for e in re.split(r"\n\s+(?=--)", options) if e.strip().startswith("--")]
    assert len(entries) == 8
    for entry in entries:
        assert "default" in entry, entry


def test_the_hexapod_command_says_where_it_writes_by_default(capsys):
    assert "(default: stdout)" in _help_text(hexapod_command, capsys)
