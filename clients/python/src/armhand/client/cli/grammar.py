"""How every `armhand` command line is parsed: one grammar for all commands.

- Options go anywhere: before a subcommand, after it, between its positionals
  (`armhand kin --json fk 0 30 100 0 45 0`, `armhand kin fk 0 30 100 0 45 0 --json`,
  `armhand arm mov 300 0 400 180 0 180 --prefix lab2`).
- `--help` prints to stdout and exits 0; a usage error prints to stderr and exits 2.
- Every help text ends with the exit statuses (`exit_codes`).

Why argparse's intermixed parsing and not a pre-pass or another library: argparse already
knows each option's arity (`--tool` takes 6 numbers, `--json` none), which a pre-pass over
argv would have to duplicate, and the commands' modules all build argparse parsers. Its
`parse_intermixed_args` refuses a parser with sub-parsers, but works on each leaf parser; so
a command with subcommands is parsed as usual up to the subcommand's name, and the
subcommand's parser (`IntermixedSubParsers`) parses the rest intermixed. For the options of
the command to be accepted after the subcommand, each subcommand's parser gets a copy of the
command's options (`share_options`), with no default, so that one given before the
subcommand is not reset."""

from __future__ import annotations

import argparse
import copy
from collections.abc import Iterator
from typing import Any

from armhand.client.cli import exit_codes


def _intermixable(parser: argparse.ArgumentParser) -> bool:
    return not any(a.nargs in (argparse.PARSER, argparse.REMAINDER) for a in parser._get_positional_actions())


class IntermixedSubParsers(argparse._SubParsersAction):
    """Sub-parsers that parse their words intermixed (options between positionals). The body is
    argparse's own `_SubParsersAction.__call__`, with the one call changed."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        name, words = values[0], values[1:]
        if self.dest is not argparse.SUPPRESS:
            setattr(namespace, self.dest, name)
        chosen = self._name_parser_map.get(name)
        if chosen is None:
            raise argparse.ArgumentError(self, f"unknown {self.metavar or 'subcommand'} {name!r} "
                                               f"(choose from {', '.join(self._name_parser_map)})")
        if _intermixable(chosen):
            subnamespace, extras = chosen.parse_known_intermixed_args(words, None)
        else:
            subnamespace, extras = chosen.parse_known_args(words, None)
        for key, value in vars(subnamespace).items():
            setattr(namespace, key, value)
        if extras:  # the command's parser reports them, as argparse does
            vars(namespace).setdefault(argparse._UNRECOGNIZED_ARGS_ATTR, []).extend(extras)


def _exactly(count: int) -> type[argparse.Action]:
    """A positional taking `count` words, and saying so when given another number of them."""

    class Exactly(argparse._StoreAction):
        def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                     option_string: str | None = None) -> None:
            if len(values) != count:
                raise argparse.ArgumentError(self, f"expected {count} values, got {len(values)}")
            super().__call__(parser, namespace, values, option_string)

    return Exactly


class Parser(argparse.ArgumentParser):
    """An argparse parser whose sub-parsers (of the same class) parse intermixed."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self.register("action", "parsers", IntermixedSubParsers)

    def add_argument(self, *names: Any, **kwargs: Any) -> argparse.Action:
        # A positional of a fixed count (`nargs=6`) given 3 words makes argparse say "the
        # following arguments are required: Q", although 3 were given: take one or more, and
        # count them ourselves.
        count = kwargs.get("nargs")
        positional = bool(names) and not str(names[0]).startswith(tuple(self.prefix_chars))
        if positional and isinstance(count, int) and count > 1 and kwargs.get("action") in (None, "store"):
            kwargs["nargs"] = "+"
            kwargs["action"] = _exactly(count)
            kwargs["help"] = "; ".join(p for p in (kwargs.get("help"), f"{count} values") if p)
        return super().add_argument(*names, **kwargs)

    def parse(self, words: list[str]) -> argparse.Namespace:
        """The words after the command's name; options anywhere (SystemExit on a usage error)."""
        if _intermixable(self):
            return self.parse_intermixed_args(words)
        return self.parse_args(words)  # the subcommand's parser parses its own words intermixed


def sub_parsers(parser: argparse.ArgumentParser) -> Iterator[argparse.ArgumentParser]:
    """The parsers of `parser`'s subcommands, each once (an alias shares its parser)."""
    for action in parser._actions:  # argparse has no public walk over sub-parsers
        if isinstance(action, argparse._SubParsersAction):
            yield from {id(p): p for p in action.choices.values()}.values()


def has_subcommands(parser: argparse.ArgumentParser) -> bool:
    return any(isinstance(a, argparse._SubParsersAction) for a in parser._actions)


def share_options(parent: argparse.ArgumentParser, child: argparse.ArgumentParser) -> None:
    """The parent's options (those the child does not spell itself) accepted by the child too,
    with no default: one given before the subcommand keeps its value."""
    taken = set(child._option_string_actions)
    for action in parent._actions:
        if not action.option_strings or isinstance(action, argparse._HelpAction):
            continue
        if taken.intersection(action.option_strings):
            continue  # the subcommand has an option of that name (e.g. its own --timeout)
        shared = copy.copy(action)
        shared.default = argparse.SUPPRESS
        shared.required = False  # required once, on the parser it was declared on
        child._add_action(shared)
        taken.update(action.option_strings)


def with_exit_status(parser: argparse.ArgumentParser) -> None:
    """The exit statuses at the end of `parser`'s help."""
    if parser.epilog and exit_codes.POINTER in parser.epilog:
        return
    parser.epilog = f"{parser.epilog}\n\n{exit_codes.POINTER}" if parser.epilog else exit_codes.POINTER


def finish(parser: argparse.ArgumentParser) -> None:
    """Every subcommand of `parser`, at any depth: the options of its parents, the exit statuses."""
    with_exit_status(parser)
    for child in sub_parsers(parser):
        share_options(parser, child)
        finish(child)
