"""The walkthrough of deploy/README.md as data: its shell blocks, in order, each with the
machine it runs on (the block's first line, `# on <machine>`)."""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
README = REPO / "deploy" / "README.md"
SECTION = "## A lab, step by step"
_BLOCK = re.compile(r"```sh\n(.*?)```", re.S)


@dataclass(frozen=True)
class Step:
    machine: str
    line: str  # as written, comment included

    @property
    def command(self) -> str:
        """The line without its trailing comment (a `#` that starts a word)."""
        words = shlex.split(self.line, comments=True)
        return shlex.join(words) + (" &" if self.background else "") if words else ""

    @property
    def background(self) -> bool:
        return bool(re.search(r"&\s*(#.*)?$", self.line))

    @property
    def words(self) -> list[str]:
        words = shlex.split(self.line, comments=True)
        return [w for w in words if w != "&"]


def walkthrough_steps(readme: Path = README) -> list[Step]:
    """Every command of the walkthrough section, in order."""
    text = readme.read_text()
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    section = text[start:end if end != -1 else len(text)]
    steps: list[Step] = []
    for block in _BLOCK.findall(section):
        lines = [line for line in block.splitlines() if line.strip()]
        header = re.fullmatch(r"# on ([a-z0-9-]+)", lines[0].strip()) if lines else None
        assert header, f"a walkthrough block must start with '# on <machine>': {lines[:1]}"
        steps += [Step(header.group(1), line) for line in lines[1:]]
    return steps


def pip_installs(steps: list[Step]) -> dict[str, list[str]]:
    """machine -> the distributions its `pip install --find-links dist ...` line names."""
    out: dict[str, list[str]] = {}
    for step in steps:
        words = [w for w in step.words if w != "sudo"]
        if len(words) > 2 and words[0].endswith("/bin/pip") and words[1] == "install":
            assert words[2:4] == ["--find-links", "dist"], step.line
            out[step.machine] = words[4:]
    return out
