"""`armhand <device> OP ...`, derived from the device's command set
(`armhand.schemas.device.DeviceCommands`): one subcommand per op, named as the op with dashes,
its arguments from the command struct's fields (`field_arguments`), its help from the struct's
docstring and the fields' descriptions, its reply wait from the command itself
(`reply_timeout_s()`) and its printing from the reply's type. A new op in the schema is a new
subcommand with no edit here or in the device's command module.

Besides the ops, `state` prints the latest state the device server published. `--json` and
`--timeout`, like every option, may come before or after the op (`grammar`). Exit status
(`exit_codes`): 0 done, 1 refused (the reason on stderr), 2 bad arguments (also what the
contract refuses before anything is sent), 3 no server reachable or not allowed
(`forbidden`), 4 no reply in time."""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import msgspec

from armhand.client.cli import exit_codes
from armhand.client.cli.cli_support import fmt, run_with_cell
from armhand.client.cli.field_arguments import UNSET, FieldArgument, field_arguments
from armhand.client.cli.words import BadArguments
from armhand.schemas import BadRequest, checked
from armhand.schemas.common import Command
from armhand.schemas.device import DeviceCommands

Printer = Callable[[Any], None]
STATE_WAIT_S = 3.0  # how long `state` waits for a first publication when --timeout is not given


@dataclass(frozen=True)
class Subcommand:
    """One op on the command line: its struct and the arguments its fields became."""

    command: type[Command]
    arguments: tuple[FieldArgument, ...]

    @property
    def name(self) -> str:
        return self.command.op_name().replace("_", "-")

    def build(self, args: argparse.Namespace) -> Command:
        """The command the parsed arguments ask for; BadArguments if the struct refuses them."""
        fields = {}
        for argument in self.arguments:
            value = argument.value(args)
            if value is not UNSET:
                fields[argument.name] = value
        try:
            return self.command(**fields)
        except (TypeError, ValueError) as error:  # the struct's own checks (__post_init__)
            raise BadArguments(str(error)) from None


def subcommands(commands: DeviceCommands) -> dict[str, Subcommand]:
    """Every op's subcommand, by its name on the command line."""
    made = (Subcommand(c, field_arguments(c, skip=_filled_by_the_client(c))) for c in commands.commands)
    return {s.name: s for s in made}


def _filled_by_the_client(command: type[Command]) -> frozenset[str]:
    # A move's `client` says whose lease it is sent under: the client library fills it in.
    return frozenset({"client"}) if command.motion else frozenset()


def summary(command: type[Command]) -> str:
    """One line for the op list: the struct's docstring, else what the op answers."""
    doc = inspect.getdoc(command) if command.__doc__ else None
    if doc:
        return doc.split("\n\n")[0].replace("\n", " ")
    answers = [f for f in command.reply.__struct_fields__ if f != "ok"]
    return "answers " + ", ".join(answers) if answers else "answers ok"


@dataclass(frozen=True)
class DeviceCli:
    """The `armhand <device>` command: `formatters` print replies by their type (a reply of
    any other type is printed field by field), `print_state` the latest state, and `aliases`
    are further names of an op's subcommand, for spellings in use."""

    commands: DeviceCommands
    formatters: Mapping[type, Printer]
    print_state: Printer
    aliases: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--json", action="store_true", help="print the reply as JSON")
        parser.add_argument("--timeout", type=float, help="seconds to wait for the reply (default: what the op "
                            "needs, e.g. longer for --mode wait; else the connection's)")
        sub = parser.add_subparsers(dest="op", required=True, metavar="OP")
        for name, subcommand in subcommands(self.commands).items():
            for spelling in (name, *self.aliases.get(subcommand.command.op_name(), ())):
                # A parser of its own per spelling: the network flags are added to each one.
                self._add_op(sub, spelling, subcommand, alias_of=None if spelling == name else name)
        if "state" not in self.commands.by_op:
            p = sub.add_parser("state", help=f"the latest published {self.commands.device} state")
            p.set_defaults(subcommand=None)

    def _add_op(self, sub: Any, spelling: str, subcommand: Subcommand, alias_of: str | None) -> None:
        command = subcommand.command
        line = summary(command) if alias_of is None else f"the same as {alias_of}"
        doc = inspect.getdoc(command) if command.__doc__ else None
        p = sub.add_parser(spelling, help=line, description=doc or line,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        for argument in subcommand.arguments:
            argument.add_to(p)
        p.set_defaults(subcommand=subcommand)

    def run(self, args: argparse.Namespace) -> int:
        device = self.commands.device
        subcommand: Subcommand | None = args.subcommand
        if subcommand is None:
            return self._run_state(args)
        try:
            command = subcommand.build(args)
            checked(command, self.commands.union, ops=self.commands.ops)  # a refusal here is a bad argument
        except (BadArguments, BadRequest) as error:
            print(f"armhand {device} {args.op}: {error}", file=sys.stderr)
            return exit_codes.USAGE

        async def action(cell: Any) -> int:
            # No --timeout: the client waits what the command asks for (`reply_timeout_s()`).
            reply = await getattr(cell, device).send(command, timeout=args.timeout)
            self.show(typed(reply, command.reply), args.json)
            return exit_codes.OK

        return run_with_cell(args, action, device)

    def _run_state(self, args: argparse.Namespace) -> int:
        device = self.commands.device
        wait = args.timeout or STATE_WAIT_S

        async def action(cell: Any) -> int:
            try:
                state = await getattr(cell, device).state(timeout=wait)
            except TimeoutError:
                print(f"no {device} state arrived within {wait:g} s; is `armhand serve {device}` running under "
                      "this --prefix?", file=sys.stderr)
                return exit_codes.UNAVAILABLE
            if args.json:
                print(json.dumps(plain(state), indent=2))
            else:
                self.print_state(plain(state))
            return exit_codes.OK

        return run_with_cell(args, action, device)

    def show(self, reply: Any, as_json: bool) -> None:
        if as_json:
            print(json.dumps(plain(reply), indent=2))
            return
        for kind in type(reply).__mro__:
            if kind in self.formatters:
                self.formatters[kind](reply)
                return
        print_fields(reply)


def typed(reply: Any, kind: type) -> Any:
    """The reply as its struct (a client may hand over the plain map); as it came if it does
    not fit, so that it is still printed."""
    if isinstance(reply, msgspec.Struct):
        return reply
    try:
        return msgspec.convert(reply, kind)
    except msgspec.ValidationError:
        return reply


def plain(message: Any) -> Any:
    """The plain map of a reply or state, as the wire carries it."""
    if isinstance(message, msgspec.Struct):
        return msgspec.to_builtins(message)
    return message


def print_fields(reply: Any) -> None:
    """Any reply without a printer of its own: `ok  field = value ...`."""
    body = {k: v for k, v in plain(reply).items() if k != "ok"}
    print("ok" + "".join(f"  {k} = {fmt(v)}" for k, v in body.items()))
