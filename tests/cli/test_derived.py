"""`armhand arm|hand OP` is derived from the command sets: every op has a subcommand with a
working --help, its words become the struct the op names, and an op added to a command set
is a subcommand with no edit in the CLI."""

from __future__ import annotations

import argparse
import re
import shlex

import pytest

from armhand.client.cli import arm_command, hand_command
from armhand.client.cli.device_commands import DeviceCli, subcommands
from armhand.client.cli.grammar import Parser, finish
from armhand.client.cli.main import main
from armhand.schemas import checked
from armhand.schemas.arm import ARM, ARM_COMMANDS, ArmCommand, FlagReply, Stop
from armhand.schemas.common import Command
from armhand.schemas.device import DeviceCommands
from armhand.schemas.hand import HAND

DEVICES = {"arm": (ARM, arm_command), "hand": (HAND, hand_command)}
EVERY_OP = [(device, c.op_name()) for device, (commands, _) in DEVICES.items() for c in commands.commands]


def parser_of(cli: DeviceCli) -> argparse.ArgumentParser:
    """The device's parser under the command line's grammar (options after the op too)."""
    parser = Parser(prog="armhand test")
    cli.add_arguments(parser)
    finish(parser)
    return parser


def parsed(line: str) -> argparse.Namespace:
    device, *words = shlex.split(line)
    return parser_of(DEVICES[device][1].CLI).parse(words)


def built(line: str) -> Command:
    args = parsed(line)
    return args.subcommand.build(args)


@pytest.mark.parametrize(("device", "op"), EVERY_OP)
def test_every_op_has_a_subcommand_with_help(device, op, capsys):
    assert main([device, op.replace("_", "-"), "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: armhand {device} {op.replace('_', '-')}")
    assert "--prefix" in out  # the network flags after the op too


@pytest.mark.parametrize("device", DEVICES)
def test_the_device_help_lists_every_op_and_state(device, capsys):
    assert main([device, "--help"]) == 0
    out = capsys.readouterr().out
    for command in DEVICES[device][0].commands:
        assert f"    {command.op_name().replace('_', '-')} " in out
    assert "    state " in out


# What the spellings in README, deploy/README and the tests build; each is checked by the
# decoder the server uses, as the client would before sending it.
SPELLINGS = {
    "arm cntl on": {"op": "cntl", "on": True},
    "arm servo off": {"op": "servo", "on": False},
    "arm tool 0 0 120 0 0 0": {"op": "tool", "target": [0, 0, 120, 0, 0, 0]},
    "arm base P_NBASE": {"op": "base", "target": "P_NBASE"},
    "arm set-position P0 --current": {"op": "set_position", "name": "P0", "current": True},
    "arm set-position p1 300 0 400 180 0 180 --flag 7":
        {"op": "set_position", "name": "P1", "target": [300, 0, 400, 180, 0, 180], "flag": 7},
    "arm set-position P9 300 -100 400 -180 0 180":
        {"op": "set_position", "name": "P9", "target": [300, -100, 400, -180, 0, 180]},
    "arm set-joints J1 0 30 100 0 45 0": {"op": "set_joints", "name": "J1", "q": [0, 30, 100, 0, 45, 0]},
    "arm mvj 0 30 100 0 45 0": {"op": "mvj", "target": [0, 30, 100, 0, 45, 0]},
    "arm mvj J1 --mode now": {"op": "mvj", "target": "J1", "mode": "now"},
    "arm mov 300 0 400 180 0 180 --flag 7 --mode wait":
        {"op": "mov", "target": [300, 0, 400, 180, 0, 180], "flag": 7, "mode": "wait"},
    "arm mov P1*P3": {"op": "mov", "target": "P1*P3"},
    "arm mov " + " ".join(["1 0 0 300", "0 1 0 0", "0 0 1 400", "0 0 0 1"]):
        {"op": "mov", "target": [[1, 0, 0, 300], [0, 1, 0, 0], [0, 0, 1, 400], [0, 0, 0, 1]]},
    "arm mvs P1 --mode now": {"op": "mvs", "target": "P1", "mode": "now"},
    "arm mvt 0 0 50 0 0 0 --straight": {"op": "mvt", "target": [0, 0, 50, 0, 0, 0], "straight": True},
    "arm mvc P1 P2 P3": {"op": "mvc", "targets": ["P1", "P2", "P3"]},
    "arm mvr '300 0 400 180 0 180' 310,0,400,180,0,180 P3":
        {"op": "mvr", "targets": [[300, 0, 400, 180, 0, 180], [310, 0, 400, 180, 0, 180], "P3"]},
    "arm spd 200": {"op": "spd", "value": 200.0},
    "arm ovrd 50": {"op": "ovrd", "value": 50},
    "arm accel 60 70": {"op": "accel", "acc": 60, "dec": 70},
    "arm accel 60": {"op": "accel", "acc": 60},
    "arm wait-stop": {"op": "wait_stop"},
    "arm wait-stop --timeout-s 30": {"op": "wait_stop", "timeout_s": 30.0},
    "arm get-position --json": {"op": "get_position"},
    "arm acquire alice": {"op": "acquire", "client": "alice"},
    "hand move " + " ".join(["nan"] * 6 + ["45"] + ["nan"] * 13) + " --ms 100 --clamp":
        {"op": "move", "q": [[None] * 5, [None, 45, None, None, None], [None] * 5, [None] * 5], "ms": 100,
         "clamp": True},
    "hand pulses 15=1500 14=1600 --ms 500": {"op": "move_pulses", "pw": {"15": 1500, "14": 1600}, "ms": 500},
    "hand move-pulses 15=1500": {"op": "move_pulses", "pw": {"15": 1500}},
    "hand wait-stop --timeout 5": {"op": "wait_stop", "timeout_s": 5.0},
    "hand limits": {"op": "limits"},
}


@pytest.mark.parametrize("line", SPELLINGS)
def test_a_spelling_in_use_builds_its_command(line):
    import msgspec

    command = built(line)
    device = DEVICES[line.split()[0]][0]
    checked(command, device.union, ops=device.ops)
    assert msgspec.to_builtins(command) == SPELLINGS[line]


def test_a_move_leaves_the_lease_client_to_the_client_library():
    for commands in (ARM, HAND):
        for subcommand in subcommands(commands).values():
            names = {a.name for a in subcommand.arguments}
            assert ("client" in names) == (not subcommand.command.motion and "client" in
                                           subcommand.command.__struct_fields__), subcommand.name


def test_the_reply_wait_comes_from_the_command():
    wait = ARM.by_op["mov"](target="P1", mode="wait").reply_timeout_s()
    assert wait is not None and built("arm mov P1 --mode wait").reply_timeout_s() == wait
    hand_wait = HAND.by_op["wait_stop"](timeout_s=5).reply_timeout_s()
    assert built("hand wait-stop --timeout 5").reply_timeout_s() == hand_wait
    args = parsed("arm get-state --timeout 2")
    assert args.timeout == 2.0 and args.subcommand.build(args).reply_timeout_s() is None


def test_an_op_added_to_a_command_set_is_a_subcommand_with_no_cli_edit(capsys):
    class GetFlagAgain(Command, tag="get_flag_again"):
        """Read the posture flag once more."""

        reply = FlagReply
        reads = True

    extended = DeviceCommands("arm", ArmCommand | GetFlagAgain, (*ARM_COMMANDS, GetFlagAgain), stop=Stop)
    cli = DeviceCli(extended, formatters=arm_command.CLI.formatters, print_state=arm_command.print_state)
    args = parser_of(cli).parse(["get-flag-again", "--json"])
    assert args.subcommand.build(args) == GetFlagAgain() and args.json
    with pytest.raises(SystemExit):
        parser_of(cli).parse_args(["--help"])
    assert re.search(r"get-flag-again +Read the posture flag once more\.", capsys.readouterr().out)


@pytest.mark.parametrize(("line", "says"), [
    ("arm mov 1 2 3", "6 numbers"),
    ("arm mov P1 --flag 9", "9 is outside 0..7"),
    ("arm ovrd 500", "500 is outside 1..100"),
    ("arm set-position P0", "give exactly one of target"),
    ("arm set-joints J1 1 2 3", "expected 6 numbers, got 3"),
    ("arm mvj 1 2 3", "6 joint angles"),
    ("arm cntl maybe", "expected on or off"),
    ("arm acquire 'a b'", "client: Expected `str` matching regex"),
    ("hand move 1 2", "expected 20 numbers"),
    ("hand pulses foo", "expected KEY=VALUE"),
    ("hand pulses 40=1500", "pw (key)"),
])
def test_bad_arguments_exit_2_before_anything_is_sent(line, says, capsys):
    # A prefix nobody serves: had anything been sent, the exit would be 3 (no server).
    words = [*shlex.split(line), "--prefix", "armhand-nobody-here", "--no-multicast-scouting"]
    assert main(words) == 2  # argparse's own refusals too: main returns their status
    assert says in capsys.readouterr().err
