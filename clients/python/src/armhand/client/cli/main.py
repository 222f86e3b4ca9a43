"""The `armhand` command line: one entry point, subcommands from the registry."""

from __future__ import annotations

import argparse
import importlib
import sys

from armhand.client.cli.registry import COMMANDS, Command, find, groups
from armhand.runtime import zenoh_config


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
        "explains one command.\n"
    )


def _parser(command: Command, module) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=f"armhand {command.name}",
        description=getattr(module, "DESCRIPTION", None) or module.HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    module.add_arguments(parser)
    zenoh_config.add_arguments(parser)
    for action in parser._actions:  # argparse has no public walk over sub-parsers
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                zenoh_config.add_arguments(sub, with_defaults=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    command, used = find(argv)
    if command is None:
        if argv[0] in groups():
            print(_usage((argv[0],)), file=sys.stdout if len(argv) == 1 else sys.stderr)
            return 0 if len(argv) > 1 and argv[1] in ("-h", "--help") else 2
        print(f"armhand: unknown command {argv[0]!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    if not command.available():
        print(command.missing(), file=sys.stderr)
        return 2
    try:
        module = importlib.import_module(command.module)
    except ImportError as error:  # a dependency of the command's distribution is absent here
        print(f"{command.missing()} ({error})", file=sys.stderr)
        return 2
    args = _parser(command, module).parse_args(argv[used:])
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `armhand ... | head`: the reader left, nothing more to say
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
