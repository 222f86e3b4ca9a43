"""Which documented commands can run in the test's own process, and their argv.

A CLI process costs its interpreter start and imports (0.4-0.6 s of CPU, several seconds of
wall time on a loaded machine); the docs show about a hundred commands. A plain one-line
`uv run armhand <client command> ...` (no shell syntax, no environment assignment, no
here-document, not long-running) runs through the same `main(argv)` in this process
(tests/fixtures/cli_in_process.py). Everything else, and the service-side commands (monitor,
record, simulators, servers, ...), which hold threads and ports beyond their return, run in
bash as written."""

from __future__ import annotations

import re
import shlex

from tests.docs.block_script import localised
from tests.docs.shell_blocks import Block, Command

# Commands that end with their work and leave nothing running in the process (the monitor
# and the recorder keep Rerun's sinks, the rest are services).
IN_PROCESS = {"arm", "hand", "coord", "kin", "state", "list", "echo", "hz", "urdf", "export", "replay"}
_SHELL_ONLY = re.compile(r"[|&;<>()$`]")
_BACKGROUND = re.compile(r"&\s*(#.*)?$")


def needs_one_shell(block: Block) -> bool:
    """A block that starts something in the background and waits for it runs in one shell."""
    return any(_BACKGROUND.search(c.text.splitlines()[0]) or c.text.strip() == "wait" for c in block.commands)


def argv_of(command: Command, endpoint: str) -> list[str] | None:
    """`armhand`'s argv when `command` can run in this process, else None."""
    if command.forever or "\n" in command.text:
        return None
    words = shlex.split(localised(command.text, endpoint), comments=True)
    if words[:3] != ["uv", "run", "armhand"] or any(_SHELL_ONLY.search(w) for w in _unquoted(command.text)):
        return None
    argv = words[3:]
    first = next((w for w in argv if not w.startswith("-")), None)
    return argv if first in IN_PROCESS or (first is None and argv in (["--help"], ["-h"])) else None


def _unquoted(text: str) -> list[str]:
    """The parts of the line outside quotes, up to a comment: where shell syntax would act."""
    lexer = shlex.shlex(text, posix=False, punctuation_chars=True)
    lexer.whitespace_split = True
    return [t for t in lexer if not (t[:1] in "'\"" and t[-1:] == t[:1])]
