"""deploy/systemd/*: every unit's ExecStart (drop-ins included, templates as their documented
instances) is an armhand command line under /opt/armhand/bin that the armhand CLI parses
(right sub-command, known flags), restarts on failure, and names files under /etc/armhand that
the deploy folder provides a template for. How the units run is tests/units'."""

from __future__ import annotations

import importlib
import shlex
from pathlib import Path

import pytest

from armhand.client.cli.main import build_parser  # (the CLI's own parser: what systemd will run)
from armhand.client.cli.registry import find
from tests.deploy.deploy_helpers import DEPLOY
from tests.units.unit_files import all_units, exec_argv

UNITS = all_units()
ROOTS = {"C": "/var/cache", "S": "/var/lib", "E": "/etc"}
# What a lab copies to each /etc/armhand file (deploy/README.md), as globs under deploy/.
TEMPLATES = {
    "services.toml": "hosts/*/services.toml",
    "zenoh.json5": "hosts/*/routed.json5",
    **{f"zenoh-{service}.json5": "hosts/*/routed.json5" for service in ("arm", "hand", "kin", "coord")},
    "router.json5": "router.json5",
}


def _armhand_argv(argv: list[str]) -> list[str]:
    if argv[:2] == ["/bin/sh", "-c"]:  # sh -c 'exec armhand ...': the command inside
        argv = shlex.split(argv[2])
        argv = argv[1:] if argv[0] == "exec" else argv
    assert argv[0] == "/opt/armhand/bin/armhand", argv
    return argv[1:]


def test_there_are_units():
    names = {u.name for u in UNITS}
    assert names >= {"armhand-router.service", "armhand-serve@arm.service", "armhand-serve@hand.service",
                     "armhand-serve@kin.service", "armhand-serve@coord.service", "armhand-up.service",
                     "armhand-record.service"}


@pytest.mark.parametrize("unit", UNITS, ids=[u.name for u in UNITS])
def test_unit_runs_an_armhand_command_and_restarts(unit):
    assert unit.value("Service", "Restart") == "on-failure"
    argv = _armhand_argv(exec_argv(unit, ROOTS, {}))
    command, used = find(argv)
    assert command is not None, argv
    args = build_parser(command, importlib.import_module(command.module)).parse(argv[used:])
    if unit.instance:
        assert command.words == ("serve", unit.instance)
    for name in ("config", "zenoh_config"):
        value = getattr(args, name, None)
        if value is not None:
            path = Path(str(value))
            assert path.parent == Path("/etc/armhand"), value
            assert sorted(DEPLOY.glob(TEMPLATES[path.name])), f"no template in deploy/ for {value}"
