"""The ``hcs-gym`` command itself: version, bare call, one error style, Ctrl-C, every --help."""

from __future__ import annotations

import argparse
import re
from importlib.metadata import version

import pytest

from agents import cli
from agents.commands import _options

COMMANDS = (
    "check",
    "compare",
    "demo",
    "drive",
    "import-log",
    "model-me",
    "optimize",
    "record",
    "replay",
    "rollout",
    "select",
    "similarity",
    "teach",
    "train",
    "train-bc",
    "train-rl",
)
RST_MARKUP = re.compile(r"``|:(class|func|mod|meth|data|attr):`")


def subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """command name -> its parser."""
    (action,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


@pytest.fixture
def failing_command(monkeypatch: pytest.MonkeyPatch) -> list[BaseException]:
    """``hcs-gym replay`` made to raise whatever the test puts in the returned list."""
    raised: list[BaseException] = []

    def run(args: argparse.Namespace) -> int:
        raise raised[0]

    monkeypatch.setattr("agents.commands.replay.run", run)
    return raised


def test_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"hcs-gym {version('hcs-gym')}"


def test_bare_command_prints_the_help_and_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("usage: hcs-gym")
    assert all(command in printed for command in COMMANDS)


def test_every_command_is_listed_and_helpers_are_not() -> None:
    assert tuple(subparsers(cli.build_parser())) == COMMANDS


@pytest.mark.parametrize(
    "error", [ValueError("bad --thing: 3\nsecond line"), FileNotFoundError("no such file")]
)
def test_an_error_is_one_line_and_exit_2(
    error: Exception, failing_command: list[BaseException], capsys: pytest.CaptureFixture[str]
) -> None:
    failing_command.append(error)
    assert cli.main(["replay", "somewhere"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("hcs-gym replay: error: ")
    assert captured.err.count("\n") == 1
    assert "Traceback" not in captured.err
    assert str(error).splitlines()[0] in captured.err


def test_debug_shows_the_traceback(failing_command: list[BaseException]) -> None:
    failing_command.append(ValueError("bad input"))
    with pytest.raises(ValueError, match="bad input"):
        cli.main(["--debug", "replay", "somewhere"])


def test_ctrl_c_exits_130_with_one_line(
    failing_command: list[BaseException], capsys: pytest.CaptureFixture[str]
) -> None:
    failing_command.append(KeyboardInterrupt())
    assert cli.main(["replay", "somewhere"]) == 130
    assert capsys.readouterr().err == "hcs-gym replay: interrupted\n"


def test_other_exceptions_are_not_hidden(failing_command: list[BaseException]) -> None:
    failing_command.append(RuntimeError("a bug"))
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["replay", "somewhere"])


@pytest.mark.parametrize("command", COMMANDS)
def test_every_help_shows_defaults_in_one_style(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main([command, "--help"])
    assert exit_info.value.code == 0
    printed = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert printed.startswith(f"usage: hcs-gym {command}")
    assert not RST_MARKUP.search(printed), printed
    # "default" only ever as "(default: ...)"
    assert printed.count("default") == printed.count("(default: "), printed
    parser = subparsers(cli.build_parser())[command]
    for action in parser._actions:
        default = action.default
        if not action.option_strings or default in (None, False, [], argparse.SUPPRESS):
            continue
        assert f"(default: {_options.shown(default)}" in printed or "(default: " in (action.help or ""), (
            action.option_strings
        )


def test_choices_are_listed_in_the_help() -> None:
    helps = {name: parser.format_help() for name, parser in subparsers(cli.build_parser()).items()}
    flat = {name: " ".join(text.split()) for name, text in helps.items()}
    assert "{full,tiny}" in flat["compare"] and "{ppo,sac,td3}" in flat["train-rl"]
    for command in ("compare", "demo", "record"):
        assert _options.listing(_options.PRESET_NAMES) in flat[command]
    assert "{variable,sinusoidal,sigmoidal}" in flat["train"] and "{tanh,relu}" in flat["train-bc"]


def test_no_rst_markup_in_any_help_text() -> None:
    parser = cli.build_parser()
    texts = [parser.description or ""]
    for sub in [parser, *subparsers(parser).values()]:
        texts += [sub.description or "", sub.epilog or ""]
        texts += [action.help or "" for action in sub._actions]
    offending = [text for text in texts if RST_MARKUP.search(text)]
    assert not offending


def test_the_names_offered_are_the_libraries_names() -> None:
    """The choices are spelled out in agents.commands._options so that --help imports nothing heavy."""
    from agents.cascade.activations import CANDIDATE_POOLS
    from agents.compare.budget import BUDGETS
    from agents.imitation.bc import ACTIVATIONS
    from agents.rl.settings import ALGORITHMS, NORMALIZATIONS
    from agents.scripted import PRESETS

    assert tuple(PRESETS) == _options.PRESET_NAMES
    assert tuple(BUDGETS) == _options.BUDGET_NAMES
    assert _options.RL_ALGORITHMS == ALGORITHMS
    assert _options.RL_NORMALIZATIONS == NORMALIZATIONS
    assert tuple(CANDIDATE_POOLS) == _options.HCS_CANDIDATE_POOLS
    assert tuple(ACTIVATIONS) == _options.BC_ACTIVATIONS


def test_help_formatter_shows_values_as_typed() -> None:
    assert _options.shown([10.0, 20.5]) == "10 20.5"
    assert _options.shown(2000.0) == "2000"
    assert _options.shown("50%") == "50%%"
