"""The stages' configurations: options built from their fields (and every
``klfd.LearningConfig`` field), the command line derived from a
configuration, and ``klfd run``'s stages as calls of the same functions the
commands call."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import pytest

from klfd.errors import ParameterError, UserError
from klfd.learning import LearningConfig
from workstation import config_options
from workstation.chain import PROFILES, plan
from workstation.cli import evaluate, learn, letters, teach
from workstation.config_options import (
    add_options,
    add_overrides,
    apply_overrides,
    command_line,
    config_from,
    option,
    translated,
)
from workstation.presets import LETTERS, ROBOT, ROBOT_PAPER
from workstation.stages.learn_stage import LearnConfig

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
COMMANDS = {"teach": teach, "learn": learn, "evaluate": evaluate, "letters": letters}


def _parse(command: str, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=f"klfd {command}")
    COMMANDS[command].configure(parser)
    return parser.parse_args(argv)


def _config_of(command: str, argv: list[str]):
    """The configuration ``klfd COMMAND ARGV`` hands its stage function (its ``run`` up to the call)."""
    captured = {}
    module = COMMANDS[command]
    name = {"teach": "teach_main", "learn": "learn_main", "evaluate": "evaluate_main",
            "letters": "letters_main"}[command]
    stage = __import__(f"workstation.stages.{command}_stage", fromlist=[name])
    original = getattr(stage, name)
    try:
        setattr(stage, name, lambda config, **_: captured.setdefault("config", config) and 0)
        module.run(_parse(command, argv))
    finally:
        setattr(stage, name, original)
    return captured["config"]


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_each_stage_of_klfd_run_is_the_configuration_its_command_line_gives(tmp_path, profile):
    """The chain calls stage functions with configurations; the command it
    shows for each, parsed by that command, gives the same configuration."""
    for stage in plan(tmp_path, PROFILES[profile], SESSIONS):
        assert stage.argv[0] == stage.command
        assert _config_of(stage.command, list(stage.argv[1:])) == stage.config, stage.name


def test_klfd_run_teaches_scoop_pour_and_maps_its_pairs(tmp_path):
    """scoop_pour is in every profile's chain: the quick profile teaches its
    [small] session and maps 6 pairs of KLfD and TP-KLfD, the paper profile
    the full session with the map's default pairs (16), the tiny one no map."""
    stages = {name: {stage.name: stage for stage in plan(tmp_path, PROFILES[name], SESSIONS)} for name in PROFILES}
    quick, paper, tiny = (stages[name] for name in ("quick", "paper", "tiny"))
    assert quick["teach-scoop_pour"].config.small and not quick["teach-scoop"].config.small
    assert "--small" in quick["teach-scoop_pour"].argv
    evaluate = quick["evaluate-scoop_pour"].config
    assert (evaluate.map, evaluate.map_pairs, evaluate.methods) == (True, 6, "demos,klfd,klfd_task")
    assert quick["evaluate-scoop"].config.map_pairs is None and quick["evaluate-scoop"].config.methods is None
    assert not paper["teach-scoop_pour"].config.small
    evaluate = paper["evaluate-scoop_pour"].config
    assert (evaluate.map, evaluate.map_pairs, evaluate.methods) == (True, None, None)
    assert tiny["teach-scoop_pour"].config.small and not tiny["evaluate-scoop_pour"].config.map
    for chain in stages.values():
        assert list(chain).index("teach-scoop_pour") == list(chain).index("teach-place") + 1


def test_every_learning_parameter_is_an_option_and_round_trips(tmp_path):
    """Each ``LearningConfig`` field is an option of klfd learn (no list of
    options to keep), and a configuration with changed fields gives back
    the command line that makes it."""
    names = [field.name for field in dataclasses.fields(LearningConfig) if field.name != "learner"]
    args = _parse("learn", [str(tmp_path)])
    assert all(not hasattr(args, name) for name in names)  # not given: the preset's value stays
    parser = argparse.ArgumentParser()
    learn.configure(parser)
    flags = {flag for action in parser._actions for flag in action.option_strings}
    assert {"--" + name.replace("_", "-") for name in names} <= flags
    changed = ROBOT_PAPER.replace(threshold=0.02, cutoff_hz=None, keyframe_velocities=True, mode_gap=None,
                                  weights=(1.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5), clustering="ordered-split",
                                  cluster_distance_threshold=0.03, alignment_samples=50)
    config = LearnConfig(directory=tmp_path, learner="paper", learning=changed)
    argv = command_line("learn", config)
    assert argv[:4] == ["learn", str(tmp_path), "--learner", "paper"]
    assert "--keyframe-velocities" in argv and argv[argv.index("--cutoff-hz") + 1] == "none"
    assert _config_of("learn", argv[1:]) == config
    assert (_config_of("learn", [str(tmp_path), "--quaternion-weight", "0.5"]).learning.weights
            == (1, 1, 1, .5, .5, .5, .5))


def test_a_new_field_of_a_configuration_is_an_option_without_another_edit():
    """What adding a learning parameter amounts to: a field with a help;
    the options, the override and the command line follow."""

    @dataclasses.dataclass(frozen=True)
    class Learning:
        threshold: float = dataclasses.field(default=1.0, metadata={"help": "threshold"})
        smoothing_steps: int | None = dataclasses.field(default=None, metadata={"help": "a new parameter"})

        def replace(self, **changes):
            return dataclasses.replace(self, **changes)

    parser = argparse.ArgumentParser()
    add_overrides(parser, Learning, {"default": Learning()})
    args = parser.parse_args(["--smoothing-steps", "3"])
    changed = apply_overrides(Learning(), args)
    assert changed == Learning(smoothing_steps=3)
    assert config_options.override_arguments(changed, Learning()) == ["--smoothing-steps", "3"]
    assert apply_overrides(Learning(), parser.parse_args(["--smoothing-steps", "none"])) == Learning()


def test_a_bad_learning_value_names_the_option(tmp_path):
    with pytest.raises(UserError, match=r"^--threshold: LearningConfig.threshold: expected a positive"):
        _config_of("learn", [str(tmp_path), "--threshold", "-1"])
    with pytest.raises(UserError, match=r"^--keyframe-speed: "):
        _config_of("letters", ["--out", str(tmp_path), "--keyframe-speed", "0"])
    with pytest.raises(SystemExit):  # argparse: not a number
        _parse("learn", [str(tmp_path), "--alignment-samples", "many"])


def test_letters_options_start_from_the_letters_preset(tmp_path):
    config = _config_of("letters", ["--out", str(tmp_path), "--clustering", "ordered-split,connected",
                                    "--threshold", "2", "--cluster-distance-threshold", "30"])
    assert config.learning == LETTERS.replace(clustering="ordered-split", threshold=2.0,
                                              cluster_distance_threshold=30.0)
    assert command_line("letters", config)[-4:] == ["--threshold", "2.0", "--cluster-distance-threshold", "30.0"]
    assert _config_of("letters", ["--out", str(tmp_path)]).learning is None  # the preset itself


def test_command_options_come_from_the_configuration_fields(tmp_path):
    @dataclasses.dataclass(frozen=True)
    class Command:
        directory: Path = option(help="where", positional=True)
        count: int = option(3, always=True, help="how many")
        label: str | None = option(None, help="a label")
        quiet: bool = option(False, help="no progress")

    parser = argparse.ArgumentParser()
    add_options(parser, Command)
    config = config_from(Command, parser.parse_args([str(tmp_path), "--quiet"]))
    assert config == Command(directory=tmp_path, quiet=True)
    assert command_line("x", config) == ["x", str(tmp_path), "--count", "3", "--quiet"]


def test_a_parameter_error_becomes_the_option_the_user_typed():
    assert str(translated(ParameterError("idle_timeout", "expected seconds > 0, got 0"))) == \
        "--idle-timeout: expected seconds > 0, got 0"
    assert str(translated(ParameterError("socket_path", "x exists"),
                          {"socket_path": "--socket"})) == "--socket: x exists"


def test_the_robot_preset_of_the_learn_command_follows_the_learner(tmp_path):
    assert LearnConfig(directory=tmp_path).learning_config() == ROBOT
    assert LearnConfig(directory=tmp_path, learner="paper").learning_config() == ROBOT_PAPER
