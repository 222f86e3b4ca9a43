"""The shell blocks of README.md and docs/*.md as data: each command as written, with what
it is expected to do.

A block is a fence marked ```sh, ```bash or ```console (in a console block only the lines
after a `$ ` prompt are commands; the rest is output). Annotations, so that a reader sees
them too:

- `<!-- not run: REASON -->` on the line before a block: the block needs something a test
  machine does not have (the real arm, a display) or must not do (change the environment);
  the reason is required.
- a trailing `# exits N` on a command: N is its expected exit status (default 0).
- a trailing `# runs forever` (or `# runs until Ctrl-C`): a long-running command; it is
  started, given a few seconds, and only checked not to have failed meanwhile.

A command is one line, its `\\` continuation lines, and the body of a here-document it
opens."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```(sh|bash|console)\s*$")
NOT_RUN = re.compile(r"^<!--\s*not run:\s*(.*?)\s*-->\s*$")
EXITS = re.compile(r"#.*\bexits (\d+)\b")
FOREVER = re.compile(r"#.*\bruns (forever|until ctrl-c)\b", re.I)
HEREDOC = re.compile(r"<<-?\s*['\"]?([A-Za-z_][A-Za-z0-9_]*)['\"]?")


@dataclass(frozen=True)
class Command:
    text: str  # as written, continuation lines and here-document included
    line: int  # where it starts in its file (1-based)
    expected: int = 0
    forever: bool = False


@dataclass(frozen=True)
class Block:
    path: Path
    line: int  # the fence's line (1-based)
    commands: tuple[Command, ...]
    not_run: str | None = None  # the reason given, when the block is not run

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(REPO)}:{self.line}"


def documents(repo: Path = REPO) -> list[Path]:
    """README.md first, then the topic pages in name order."""
    return [repo / "README.md", *sorted((repo / "docs").glob("*.md"))]


def blocks_of(path: Path) -> list[Block]:
    lines = path.read_text().splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if not fence:
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), None)
        if end is None:
            raise ValueError(f"{path}:{i + 1}: a ```{fence.group(1)} block is never closed")
        body = lines[i + 1:end]
        if fence.group(1) == "console":
            body = [line[2:] if line.startswith("$ ") else "" for line in body]
        blocks.append(Block(path, i + 1, tuple(_commands(body, first_line=i + 2)), _not_run_reason(lines, i)))
        i = end + 1
    return blocks


def _not_run_reason(lines: list[str], fence_index: int) -> str | None:
    before = next((lines[j] for j in range(fence_index - 1, -1, -1) if lines[j].strip()), "")
    if "not run" not in before:
        return None
    match = NOT_RUN.match(before.strip())
    if not match or not match.group(1):
        raise ValueError(f"write '<!-- not run: REASON -->' with a reason, not {before.strip()!r}")
    return match.group(1)


def _commands(body: list[str], first_line: int) -> list[Command]:
    commands: list[Command] = []
    i = 0
    while i < len(body):
        start, text = i, body[i]
        if not text.strip() or text.lstrip().startswith("#"):
            i += 1
            continue
        while text.endswith("\\") and i + 1 < len(body):
            i += 1
            text += "\n" + body[i]
        heredoc = HEREDOC.search(text)
        if heredoc:
            terminator = heredoc.group(1)
            while i + 1 < len(body) and body[i].strip() != terminator:
                i += 1
                text += "\n" + body[i]
            if body[i].strip() != terminator:
                raise ValueError(f"line {first_line + start}: here-document never ends with {terminator}")
        i += 1
        annotation = text.splitlines()[0]
        exits = EXITS.search(annotation)
        commands.append(Command(text, first_line + start, int(exits.group(1)) if exits else 0,
                                bool(FOREVER.search(annotation))))
    return commands


def all_blocks(repo: Path = REPO) -> list[Block]:
    return [block for path in documents(repo) for block in blocks_of(path)]
