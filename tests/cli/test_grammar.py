"""One grammar for every `armhand` command: a walk over the registry (and every subcommand of
every command, e.g. `arm mov`, `hand move`, `kin fk`, `coord run`) checks that --help goes to
stdout with exit 0 and names the exit statuses, that an unknown option is a usage error on
stderr with exit 2, and that options parse wherever they stand. The exit statuses of a refusal
that means "not allowed" (3) and of a server that does not answer in time (4) are checked
against the hand server on its simulator; one real process checks the entry point's status."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib
import io
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from armhand.client.cli import exit_codes
from armhand.client.cli.grammar import sub_parsers
from armhand.client.cli.main import build_parser
from armhand.client.cli.registry import COMMANDS, groups
from armhand.client.lease import lease
from tests.cli.test_derived import SPELLINGS
from tests.fixtures.cli_in_process import run_cli, run_cli_blocking
from tests.fixtures.hand_cell import PREFIX as HAND_PREFIX
from tests.fixtures.hand_cell import hand_cell

CLI = [sys.executable, "-m", "armhand.client.cli.main"]
NOBODY = ["--prefix", "armhand-nobody-here", "--no-multicast-scouting"]


def _walk(words: tuple[str, ...], parser: argparse.ArgumentParser):
    yield words, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _walk((*words, name), child)


def _every_command() -> dict[tuple[str, ...], argparse.ArgumentParser]:
    found = {}
    for command in COMMANDS:
        if command.available():
            found.update(_walk(command.words, build_parser(command, importlib.import_module(command.module))))
    return found


PARSERS = _every_command()
PATHS = sorted(PARSERS)
LEAVES = [path for path in PATHS if not list(sub_parsers(PARSERS[path]))]
GROUPS = sorted(groups() - {c.words[0] for c in COMMANDS if len(c.words) == 1})  # sim, serve, calibrate


def _name(path: tuple[str, ...]) -> str:
    return " ".join(path)


def test_the_walk_reaches_the_subcommands():
    for path in ("arm mov", "hand move", "kin fk", "coord run", "sim cr1", "serve arm", "bench", "schema"):
        assert tuple(path.split()) in PARSERS, sorted(map(_name, PATHS))


@pytest.mark.parametrize("path", PATHS, ids=_name)
def test_help_goes_to_stdout_with_exit_0_and_names_the_exit_statuses(path):
    result = run_cli_blocking(*path, "--help")
    assert result.returncode == exit_codes.OK, result.stderr
    assert result.stdout.startswith(f"usage: armhand {_name(path)}"), result.stdout[:200]
    assert exit_codes.POINTER in result.stdout
    assert result.stderr == ""


@pytest.mark.parametrize("path", PATHS, ids=_name)
def test_an_unknown_option_is_a_usage_error_on_stderr(path):
    result = run_cli_blocking(*path, "--no-such-option", *NOBODY)
    assert result.returncode == exit_codes.USAGE, (result.stdout, result.stderr)
    assert result.stdout == ""
    assert f"usage: armhand {path[0]}" in result.stderr
    assert "error:" in result.stderr


@pytest.mark.parametrize("group", GROUPS)
def test_a_group_shows_its_commands_on_stdout_and_refuses_unknown_ones(group):
    for words in ((group,), (group, "--help"), (group, "-h")):
        shown = run_cli_blocking(*words)
        assert shown.returncode == exit_codes.OK and shown.stderr == "", shown.stderr
        assert shown.stdout.startswith(f"usage: armhand {group} COMMAND")
        assert all(f"  {c.name} " in shown.stdout for c in COMMANDS if c.words[0] == group)
    unknown = run_cli_blocking(group, "teleport")
    assert unknown.returncode == exit_codes.USAGE and unknown.stdout == ""
    assert f"unknown command '{group} teleport'" in unknown.stderr


def test_the_top_level_help_documents_every_exit_status():
    result = run_cli_blocking("--help")
    assert result.returncode == exit_codes.OK
    for status, meaning in exit_codes.MEANINGS.items():
        assert f"{status:>3}  {meaning}" in result.stdout
    assert "ZENOH_CONFIG" in result.stdout and "standard input" in result.stdout


def test_help_names_the_command_it_explains():
    explained = run_cli_blocking("help", "arm", "mov")
    assert explained.returncode == exit_codes.OK and explained.stdout.startswith("usage: armhand arm mov")
    assert explained.stdout == run_cli_blocking("arm", "mov", "--help").stdout
    assert run_cli_blocking("help", "sim").stdout.startswith("usage: armhand sim COMMAND")


def test_a_command_with_subcommands_named_alone_shows_its_help():
    for words in (("arm",), ("hand",), ("kin",), ("coord",)):
        result = run_cli_blocking(*words)
        assert result.returncode == exit_codes.OK and result.stderr == ""
        assert result.stdout.startswith(f"usage: armhand {words[0]}")


# A command line for each subcommand that needs words (positionals or required options) to
# parse: the device ops' spellings of test_derived, and these. A new subcommand that needs
# words fails `test_options_parse_anywhere` until it has one here.
EXAMPLES = (
    "arm acquire operator-1",
    "arm release operator-1",
    "arm mvr P1 P2 P3",
    "arm mvr2 P1 P2 P3",
    "arm mvr3 P1 P2 P3",
    "arm mvc P1 P2 P3",
    "arm get-alarm",
    "arm jovrd 60",
    "hand acquire operator-1",
    "hand release operator-1",
    "hand move-pulses 15=1500 --ms 500",
    "kin fk 0 30 100 0 45 0",
    "kin ik 300 0 400 180 0 180",
    "kin duration mov --from 0 30 100 0 45 0 --to 300 0 400 180 0 180",
    "kin hand-fk grasp.toml",
    "kin hand-ik tips.json",
    "coord run pick",
    "echo arm/state",
    "hz arm/state",
    "replay run.rrd",
    "export run.rrd --to run.mcap",
    "record run.rrd",
    "hand calibrate --out calibration.toml",
)
LINES = [*SPELLINGS, *EXAMPLES]
OPTIONS = ["--prefix", "lab-x", "--log-level", "error"]


def _parses(parser: argparse.ArgumentParser, words: list[str]) -> argparse.Namespace | None:
    with contextlib.redirect_stderr(io.StringIO()):
        try:
            return parser.parse(words)
        except SystemExit:
            return None


def _example(path: tuple[str, ...]) -> list[str] | None:
    """The longest example line of the subcommand `path` (which has none of its own), as words."""
    for line in sorted(LINES, key=len, reverse=True):
        words = shlex.split(line)
        if tuple(words[: len(path)]) == path:
            return words
    return None


def _command_words(path: tuple[str, ...]) -> int:
    return max(len(c.words) for c in COMMANDS if c.words == path[: len(c.words)])


@pytest.mark.parametrize("path", LEAVES, ids=_name)
def test_options_parse_anywhere(path):
    parser = PARSERS[path[: _command_words(path)]]
    sub = list(path[_command_words(path):])  # the subcommand's name(s), after the command's
    alone = _parses(parser, [*sub, *OPTIONS])
    example = _example(path)
    if alone is None:
        assert example is not None, f"add a command line for `armhand {_name(path)}` to EXAMPLES"
    words = example[len(path):] if example else []  # the example's words after the subcommand's name
    forms = {
        "options last": [*sub, *words, *OPTIONS],
        "options first": [*OPTIONS, *sub, *words],
    }
    if words and not words[0].startswith("-"):  # between positionals, not between an option and its value
        forms["options after the first word"] = [*sub, *words[:1], *OPTIONS, *words[1:]]
    parsed = {form: _parses(parser, line) for form, line in forms.items()}
    assert all(parsed.values()), {form: line for form, line in forms.items() if parsed[form] is None}
    namespaces = [vars(ns) for ns in parsed.values()]
    assert all(ns["prefix"] == "lab-x" and ns["log_level"] == "error" for ns in namespaces)
    assert all(ns == namespaces[0] for ns in namespaces), namespaces


def test_options_of_the_command_after_its_subcommand():
    """What README shows: `kin fk ... --local --json`, and `kin --json fk ...` too."""
    after = run_cli_blocking("kin", "fk", "0", "30", "100", "0", "45", "0", "--local", "--json")
    before = run_cli_blocking("kin", "--json", "--local", "fk", "0", "30", "100", "0", "45", "0")
    between = run_cli_blocking("kin", "fk", "0", "30", "100", "--json", "0", "45", "0", "--local")
    assert after.returncode == before.returncode == between.returncode == exit_codes.OK, after.stderr
    assert after.stdout == before.stdout == between.stdout and after.stdout.startswith('{"ok": true')


def test_too_few_numbers_say_how_many_were_given():
    fk = run_cli_blocking("kin", "fk", "1", "2", "3", "--local")
    assert fk.returncode == exit_codes.USAGE and "argument Q: expected 6 values, got 3" in fk.stderr
    hand = run_cli_blocking("hand", "move", "1", "2", *NOBODY)
    arm = run_cli_blocking("arm", "mov", "1", "2", "3", *NOBODY)
    assert hand.returncode == arm.returncode == exit_codes.USAGE
    assert "expected 20 numbers" in hand.stderr and "a pose is 6 numbers" in arm.stderr


def test_the_entry_point_exits_with_the_status():
    result = subprocess.run([*CLI, "hand", "move", "1", "2", *NOBODY], capture_output=True, text=True, timeout=60)
    assert result.returncode == exit_codes.USAGE and result.stdout == ""
    assert "expected 20 numbers" in result.stderr


@pytest.mark.timeout(60)
async def test_not_allowed_is_3_and_no_answer_in_time_is_4(tmp_path, zenoh_endpoint):
    flags = ["--prefix", HAND_PREFIX, "--connect", zenoh_endpoint, "--no-multicast-scouting"]
    leave = ["nan"] * 20
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        async with lease(cell.client, "operator-1", devices=("hand",)):
            taken = await run_cli("hand", "move", *leave, "--ms", "100", *flags)
        assert taken.returncode == exit_codes.UNAVAILABLE, (taken.stdout, taken.stderr)
        assert "refused (forbidden)" in taken.stderr and "operator-1" in taken.stderr
        # The server runs on this test's event loop: while the loop waits for the command,
        # blocked, the server cannot answer, as a server whose loop is stuck.
        with ThreadPoolExecutor(1) as worker:
            stuck = worker.submit(run_cli_blocking, "hand", "get-state", "--timeout", "0.5", *flags).result()
        assert stuck.returncode == exit_codes.TIMEOUT, (stuck.stdout, stuck.stderr)
        assert stuck.stderr.startswith("timeout:")
        await asyncio.sleep(0)  # the late reply goes to a query nobody waits for
        answered = await run_cli("hand", "get-state", *flags)
        assert answered.returncode == exit_codes.OK, answered.stderr
