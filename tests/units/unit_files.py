"""The deploy/systemd units read as systemd reads them, as far as the tests need: every
assignment of a key in order (drop-ins after the unit, by file name), the specifiers the units
use, Environment= and ExecStart= turned into an environment and an argv.

Not a full systemd parser: no line continuations, no `-`/`@`/`+` ExecStart prefixes, quoting
as the shell's (systemd's rules agree for the quotes the units use). Anything else found in a
unit raises, so a unit that outgrows this parser fails loudly instead of being misread."""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

SYSTEMD = Path(__file__).resolve().parents[2] / "deploy" / "systemd"
# The instances the deploy folder documents for its template.
INSTANCES = {"armhand-serve@.service": ("arm", "hand", "kin", "coord")}


@dataclass
class Unit:
    name: str  # as systemd knows it: armhand-serve@arm.service, armhand-router.service
    files: list[Path]  # the unit file, then its drop-ins
    sections: dict[str, dict[str, list[str]]] = field(default_factory=dict)

    @property
    def instance(self) -> str:
        return self.name.split("@", 1)[1].rsplit(".", 1)[0] if "@" in self.name else ""

    def values(self, section: str, key: str) -> list[str]:
        """Every assignment, in order; an empty one resets the list (systemd's rule for lists)."""
        result: list[str] = []
        for value in self.sections.get(section, {}).get(key, []):
            result = [] if value == "" else [*result, value]
        return result

    def value(self, section: str, key: str, default: str | None = None) -> str | None:
        """The last assignment (what systemd keeps for a single-valued setting)."""
        assigned = self.sections.get(section, {}).get(key)
        return assigned[-1] if assigned else default

    def has(self, section: str, key: str) -> bool:
        return key in self.sections.get(section, {})

    def flag(self, section: str, key: str) -> bool:
        return (self.value(section, key) or "no").lower() in ("yes", "true", "on", "1")


def parse_into(unit: Unit, path: Path) -> None:
    section = None
    for number, raw in enumerate(path.read_text().splitlines(), 1):
        line = raw.strip()
        if not line or line[0] in "#;":
            continue
        if line.endswith("\\"):
            raise ValueError(f"{path}:{number}: line continuations are not supported here")
        if line.startswith("[") and line.endswith("]"):
            section = line[1:-1]
            unit.sections.setdefault(section, {})
            continue
        if section is None or "=" not in line:
            raise ValueError(f"{path}:{number}: not an assignment in a section: {raw!r}")
        key, value = (part.strip() for part in line.split("=", 1))
        unit.sections[section].setdefault(key, []).append(value)


def load(name: str, directory: Path = SYSTEMD) -> Unit:
    """A unit by name, from deploy/systemd (or a host's /etc/systemd/system): an instance reads
    its template and the drop-ins of both (`armhand-serve@.service.d/`, `armhand-serve@arm.service.d/`)."""
    template = re.sub(r"@[^.]*\.", "@.", name)
    unit = Unit(name, [directory / template])
    dropins = [p for d in dict.fromkeys((template, name)) for p in (directory / f"{d}.d").glob("*.conf")]
    unit.files += sorted(dropins, key=lambda p: p.name)
    for path in unit.files:
        parse_into(unit, path)
    return unit


def all_units() -> list[Unit]:
    """Every service unit of deploy/systemd, templates as their documented instances."""
    names = []
    for path in sorted(SYSTEMD.glob("*.service")):
        instances = INSTANCES.get(path.name)
        names += [path.name.replace("@.", f"@{i}.") for i in instances] if instances else [path.name]
    return [load(n) for n in names]


def expand_specifiers(text: str, unit: Unit, roots: dict[str, str]) -> str:
    """%i %I %n %N %p and the directory roots %C (cache) %S (state) %E (configuration), %%.
    `roots` maps "C", "S", "E" to where this test's system keeps them."""
    prefix = unit.name.split("@", 1)[0] if "@" in unit.name else unit.name.rsplit(".", 1)[0]
    known = {"i": unit.instance, "I": unit.instance, "n": unit.name, "N": unit.name.rsplit(".", 1)[0], "p": prefix,
             "%": "%", **roots}

    def one(match: re.Match) -> str:
        letter = match.group(1)
        if letter not in known:
            raise ValueError(f"{unit.name}: specifier %{letter} is not known to the tests")
        return known[letter]

    return re.sub(r"%(.)", one, text)


def environment(unit: Unit, roots: dict[str, str]) -> dict[str, str]:
    """Environment= assignments (quoted words of KEY=VALUE, later ones win)."""
    env: dict[str, str] = {}
    for line in unit.values("Service", "Environment"):
        for word in shlex.split(line):
            key, value = word.split("=", 1)
            env[key] = expand_specifiers(value, unit, roots)
    return env


def exec_argv(unit: Unit, roots: dict[str, str], env: dict[str, str]) -> list[str]:
    """ExecStart= as the argv systemd executes: words, specifiers, then $VAR (a word of its
    own, split at whitespace), ${VAR} (anywhere in a word) and $$ from the unit's environment."""
    lines = unit.values("Service", "ExecStart")
    if len(lines) != 1:
        raise ValueError(f"{unit.name}: expected one ExecStart, got {lines}")
    words = [expand_specifiers(w, unit, roots) for w in shlex.split(lines[0])]
    if words[0][:1] in "-@+!:":
        raise ValueError(f"{unit.name}: ExecStart prefixes are not supported here: {words[0]}")
    argv: list[str] = []
    for word in words:
        whole = re.fullmatch(r"\$([A-Za-z_][A-Za-z0-9_]*)", word)
        if whole:
            argv += env.get(whole.group(1), "").split()
            continue
        word = re.sub(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}", lambda m: env.get(m.group(1), ""), word)
        argv.append(word.replace("$$", "$"))
    return argv
