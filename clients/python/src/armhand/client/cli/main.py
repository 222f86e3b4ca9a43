"""The `armhand` command line: one entry point, subcommands from the registry, one grammar
(`grammar`) and one set of exit statuses (`exit_codes`) for all of them.

Help is asked for with --help (or -h, or `armhand help [COMMAND]`), and also by naming a group of
commands without choosing one (`armhand`, `armhand sim`, `armhand arm`), as `ros2 topic`
does: it goes to stdout with exit 0. Anything else that does not parse is a usage error:
stderr, exit 2."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import sys
from typing import NoReturn

from armhand.client.cli import exit_codes
from armhand.client.cli.grammar import Parser, finish, has_subcommands, sub_parsers
from armhand.client.cli.registry import COMMANDS, Command, find, groups
from armhand.runtime import zenoh_config

HELP_WORDS = ("-h", "--help", "help")


def _listing(prefix: tuple[str, ...] = ()) -> str:
    lines = []
    chosen = [c for c in COMMANDS if c.words[: len(prefix)] == prefix]
    width = max(len(c.name) for c in chosen)
    for command in chosen:
        status = "" if command.available() else f"   [needs {command.distribution}]"
        lines.append(f"  {command.name:<{width}}  {command.help}{status}")
    return "\n".join(lines)


def _usage(prefix: tuple[str, ...] = ()) -> str:
    head = "armhand " + " ".join(prefix) if prefix else "armhand"
    return (
        f"usage: {head} COMMAND [options]\n\n"
        "armhand runs a Mitsubishi RV-2A arm and a TALOS hand as networked services over Zenoh.\n\n"
        f"commands:\n{_listing(prefix)}\n\n"
        "Every command takes --prefix, --connect, --listen, --no-multicast-scouting, --zenoh-config,\n"
        "--zenoh-mode, --identity (who you are to a secured lab router; default: the user name or\n"
        f"certificate CN of --zenoh-config), --config and --log-level. `{head} COMMAND --help`\n"
        "explains one command. Options may come anywhere: before or after a subcommand and its\n"
        "arguments. A file argument given as - is read from standard input. Without\n"
        f"--zenoh-config, the file in the environment variable {zenoh_config.CONFIG_ENV} is the Zenoh config;\n"
        "the flags apply on top of either.\n\n"
        f"exit status (the same for every command):\n{exit_codes.summary()}\n"
    )


def build_parser(command: Command, module) -> argparse.ArgumentParser:
    """The parser of `command` (its module imported), under the grammar: what `main` parses with."""
    parser = Parser(prog=f"armhand {command.name}", description=getattr(module, "DESCRIPTION", None) or module.HELP)
    module.add_arguments(parser)
    zenoh_config.add_arguments(parser)
    n = len(command.words)
    related = [c for c in COMMANDS if len(c.words) > n and c.words[:n] == command.words]
    if related:  # `armhand arm jog` is a command of its own, not an op of `armhand arm`
        width = max(len(c.name) for c in related)
        parser.epilog = "further commands:\n" + "\n".join(f"  armhand {c.name:<{width}}  {c.help}" for c in related)
    for sub in sub_parsers(parser):  # in their argument group; `finish` shares the command's other options
        zenoh_config.add_arguments(sub, with_defaults=False)
    finish(parser)
    return parser


def _group(argv: list[str]) -> int:
    """`armhand sim ...` where no command of the group was named."""
    rest = argv[1:]
    if not rest or rest[0] in HELP_WORDS:
        print(_usage((argv[0],)))
        return exit_codes.OK
    print(f"armhand: unknown command {' '.join(argv[:2])!r}\n\n{_usage((argv[0],))}", file=sys.stderr)
    return exit_codes.USAGE


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) > 1 and argv[0] == "help":  # `armhand help arm mov` is `armhand arm mov --help`
        return main([*argv[1:], "--help"])
    if not argv or argv[0] in HELP_WORDS:
        print(_usage())
        return exit_codes.OK
    command, used = find(argv)
    if command is None:
        if argv[0] in groups():
            return _group(argv)
        print(f"armhand: unknown command {argv[0]!r}\n\n{_usage()}", file=sys.stderr)
        return exit_codes.USAGE
    if not command.available():
        print(command.missing(), file=sys.stderr)
        return exit_codes.USAGE
    try:
        module = importlib.import_module(command.module)
    except ImportError as error:  # a dependency of the command's distribution is absent here
        print(f"{command.missing()} ({error})", file=sys.stderr)
        return exit_codes.USAGE
    parser = build_parser(command, module)
    words = argv[used:]
    if not words and has_subcommands(parser):  # `armhand arm`: what can it do?
        parser.print_help()
        return exit_codes.OK
    try:
        args = parser.parse(words)
    except SystemExit as stop:  # argparse: 0 after --help, 2 after a usage error (already printed)
        return stop.code if isinstance(stop.code, int) else exit_codes.USAGE
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        return exit_codes.INTERRUPTED
    except BrokenPipeError:  # `armhand ... | head`: the reader left, nothing more to say
        sys.stderr.close()
        return exit_codes.OK


def run_and_exit() -> NoReturn:
    """The console script (and `python -m armhand.client.cli.main`): main(), then exit.

    By the time main() returns, a command has closed its Zenoh session and written its files;
    what is left is the interpreter's teardown of numpy, numba, zenoh's runtime and every
    module, about 0.35 CPU s a process here. A cell stopping all its services at once paid
    that on two cores at the end of every demo and every test that ran one. So the process
    ends at once, after flushing its output, unless it holds Rerun: its recording sinks
    finish their files while the interpreter shuts down."""
    code = main()
    if "rerun" in sys.modules:
        sys.exit(code)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # a reader that left (`| head`), a closed stream
            stream.flush()
    os._exit(code)


if __name__ == "__main__":
    run_and_exit()
