"""deploy/make-lab-config: the committed router, host and people configs are what the roster
generates (regenerated into a temporary folder and compared), each generated json5 loads in
Zenoh, --check names a stale or orphaned file, and a roster that would give one identity's
rights to two (a duplicated name, two servers of one service) is refused."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import zenoh

from tests.deploy.deploy_helpers import DEPLOY, ROSTER, roster

GENERATOR = DEPLOY / "make-lab-config"


def generate(out: Path, *args: str, roster_file: Path = ROSTER) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(GENERATOR), "--roster", str(roster_file), "--out", str(out), *args],
                          capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated")
    result = generate(out)
    assert result.returncode == 0, result.stderr
    return out


def _generated(out: Path) -> list[str]:
    return sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())


def test_committed_files_are_what_the_roster_generates(fresh):
    files = _generated(fresh)
    assert "security/router-mtls-acl.json5" in files and "people/alice/mtls.json5" in files
    stale = [
        rel
        for rel in files
        if not (DEPLOY / rel).is_file() or (DEPLOY / rel).read_bytes() != (fresh / rel).read_bytes()
    ]
    assert not stale, f"stale generated files (run deploy/make-lab-config): {stale}"
    check = generate(DEPLOY, "--check")  # and nothing generated earlier is left over
    assert check.returncode == 0, check.stderr


def test_every_generated_json5_loads_in_zenoh(fresh):
    loaded = 0
    for path in sorted(fresh.rglob("*.json5")):
        try:
            zenoh.Config.from_file(str(path))
        except zenoh.ZError as error:
            pytest.fail(f"{path.relative_to(fresh)}: {error}")
        loaded += 1
    people, programs = roster()["people"], roster()["identities"]
    assert loaded == 2 + 2 + 2 * len(people) + 2 * len(programs) + 2 * sum(
        1 for n, e in programs.items() if e.get("host", n) == n)


def test_the_acl_gives_each_commander_its_own_keys_only(fresh):
    text = (fresh / "security" / "router-mtls-acl.json5").read_text()
    config = zenoh.Config.from_file(str(fresh / "security" / "router-mtls-acl.json5"))
    acl = json.loads(config.get_json("access_control"))
    rules = {r["id"]: r for r in acl["rules"]}
    policies = {p["id"]: p for p in acl["policies"]}
    for person in roster()["people"]:
        assert rules[f"lease-of-{person}"]["key_exprs"] == [f"armhand/lease/{person}/*"]
        assert rules[f"cmd-as-{person}"]["key_exprs"] == [
            f"armhand/arm/cmd/as/{person}",
            f"armhand/hand/cmd/as/{person}",
        ]
        assert policies[f"as-{person}"]["subjects"] == [person]
    # Nobody may declare lease tokens or send commands on keys wider than their own.
    for rule in acl["rules"]:
        for key in rule["key_exprs"]:
            if "liveliness_token" in rule["messages"]:
                assert not key.startswith("armhand/lease/") or (key.count("/") == 3 and key.endswith("/*")), rule
            if "query" in rule["messages"] and rule["flows"] == ["ingress"]:
                assert "/as/*" not in key and not key.startswith("armhand/lease"), rule
    assert "change-me" not in text  # the mTLS router holds no password at all


def test_check_names_a_stale_and_an_orphaned_file(tmp_path):
    assert generate(tmp_path).returncode == 0
    (tmp_path / "hosts" / "arm-pc" / "mtls.json5").write_text("{}")
    orphan = tmp_path / "people" / "mallory" / "mtls.json5"
    orphan.parent.mkdir()
    orphan.write_text((tmp_path / "people" / "bob" / "mtls.json5").read_text())  # a person since removed
    check = generate(tmp_path, "--check")
    assert check.returncode == 1
    assert "hosts/arm-pc/mtls.json5" in check.stderr and "people/mallory/mtls.json5" in check.stderr
    assert generate(tmp_path).returncode == 0  # writing mends it: the orphan goes with its folder
    assert generate(tmp_path, "--check").returncode == 0 and not orphan.parent.exists()


@pytest.mark.parametrize(("edit", "says"), [
    ('\n[people.arm-pc]\nabout = "a person named like a host"\n', "used twice"),
    ('\n[identities.rogue]\nserves = ["arm"]\n', "one identity answers each service"),
    ('\n[people."bad name"]\n', "not a usable name"),
    ('\n[identities.cam2]\npublishes = ["arm"]\n', "publishes must be a list of vision"),
])
def test_a_roster_that_would_share_rights_is_refused(tmp_path, edit, says):
    bad = tmp_path / "roster.toml"
    bad.write_text(ROSTER.read_text() + edit)
    result = generate(tmp_path / "out", roster_file=bad)
    assert result.returncode == 2 and says in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()


def test_help_and_names():
    help_text = subprocess.run([sys.executable, str(GENERATOR), "--help"], capture_output=True, text=True).stdout
    assert "--check" in help_text and "--roster" in help_text and "--out" in help_text
    names = subprocess.run([sys.executable, str(GENERATOR), "--names"], capture_output=True, text=True).stdout.split()
    doc = roster()
    assert names == [doc["router"]["name"], *doc["people"], *doc["identities"]]


def test_readme_access_control_table_is_the_generated_one():
    table = subprocess.run(
        [sys.executable, str(GENERATOR), "--table"], capture_output=True, text=True, check=True
    ).stdout
    assert table.strip() in (DEPLOY / "README.md").read_text(), (
        "deploy/README.md: paste `deploy/make-lab-config --table`"
    )
