"""deploy/systemd/*: every unit's ExecStart is an armhand command line that the armhand CLI
parses (right sub-command, known flags), restarts on failure, and names files under
/etc/armhand that the deploy folder provides a template for."""

from __future__ import annotations

import configparser
import importlib
import shlex

import pytest
from deploy_helpers import DEPLOY

from armhand.client.cli.main import _parser  # the CLI's own parser: what systemd will run
from armhand.client.cli.registry import find

UNITS = sorted((DEPLOY / "systemd").glob("*.service"))
INSTANCES = {"armhand-serve@.service": ["arm", "hand", "kin", "coord"]}


def _unit(path):
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    parser.optionxform = str
    parser.read(path)
    return parser


def _armhand_argv(exec_start: str) -> list[str]:
    words = shlex.split(exec_start)
    if words[0] == "/bin/sh":  # sh -c 'exec armhand ...': the command inside
        words = shlex.split(words[2].replace("$(", "").replace(")", ""))
        words = words[1:] if words[0] == "exec" else words
    assert words[0].endswith("/armhand"), exec_start
    return words[1:]


def test_there_are_units():
    assert {u.name for u in UNITS} >= {"armhand-router.service", "armhand-serve@.service", "armhand-up.service"}


@pytest.mark.parametrize("path", UNITS, ids=lambda p: p.name)
def test_unit_runs_an_armhand_command_and_restarts(path):
    unit = _unit(path)
    assert unit["Service"]["Restart"] == "on-failure"
    for instance in INSTANCES.get(path.name, [""]):
        argv = _armhand_argv(unit["Service"]["ExecStart"].replace("%i", instance).replace("%%", "%"))
        command, used = find(argv)
        assert command is not None, argv
        args = _parser(command, importlib.import_module(command.module)).parse_args(argv[used:])
        for name in ("config", "zenoh_config"):
            value = getattr(args, name, None)
            if value is not None:
                assert str(value).startswith("/etc/armhand/"), value
