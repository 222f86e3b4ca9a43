"""A documented shell block turned into one bash script that runs its commands as written and
stops at the first one that does not end as its annotation says.

Two things differ from a reader's terminal, both outside the commands' text:
- `uv run X` runs X from the workspace's environment (PATH), as `uv run` does from a clone,
  without uv's own start-up per command: a shell function named `uv` does that.
- the cell's endpoint `tcp/127.0.0.1:7447` is the test's private one, and ZENOH_CONFIG turns
  scouting off, so the commands cannot touch a cell someone else runs here.

Every variable a block sets is exported (`set -a`), so a long-running command, started in
a shell of its own under `timeout`, sees them too."""

from __future__ import annotations

import shlex

from tests.docs.shell_blocks import Block, Command

DOCUMENTED_ENDPOINT = "tcp/127.0.0.1:7447"
FOREVER_S = 4  # what a long-running command is given before it is stopped: enough to fail

# `uv run [--] PROGRAM ARGS`: the program from PATH (the workspace's .venv/bin first); any
# other uv command, or `uv run` with options, goes to the real uv.
_SHIM = r"""
uv() {
  if [ "$1" = run ] && [ -n "$2" ] && [ "${2#-}" = "$2" ]; then shift; "$@"; else command uv "$@"; fi
}
export -f uv
"""
# The same inside a long-running command's own shell, where the program replaces the shell,
# so the signal that ends it reaches the program itself.
_EXEC_SHIM = 'uv() { if [ "$1" = run ] && [ "${2#-}" = "$2" ]; then shift; exec "$@"; fi; exec uv "$@"; }; '

FAILED = 99  # the script's status when a command ended otherwise than documented


def localised(text: str, endpoint: str) -> str:
    return text.replace(DOCUMENTED_ENDPOINT, endpoint)


def long_running(command: Command, endpoint: str) -> str:
    """A bash -c argument that becomes `command` itself (a signal to it reaches the program)."""
    return _EXEC_SHIM + localised(command.text, endpoint)


def script(block: Block, endpoint: str, skip: Command | None = None) -> str:
    """The bash script of `block`; `skip`: a command the caller already runs (the cell)."""
    parts = ["set -a", _SHIM]
    for command in block.commands:
        if command == skip:
            continue
        where = shlex.quote(f"{block.path.name}:{command.line}: {command.text.splitlines()[0]}")
        if command.forever:
            parts.append(f"timeout -k 5 {FOREVER_S} bash -c {shlex.quote(long_running(command, endpoint))}")
            parts.append(_check(where, expected=124, meaning="still running after "
                                f"{FOREVER_S} s (timeout's 124)"))
        else:
            parts.append(localised(command.text, endpoint))
            parts.append(_check(where, expected=command.expected, meaning=str(command.expected)))
    return "\n".join(parts) + "\n"


def _check(where: str, expected: int, meaning: str) -> str:
    return (f"__rc=$?; if [ $__rc -ne {expected} ]; then "
            f"echo \"documented command ended with $__rc, expected {meaning}: \"{where} >&2; exit {FAILED}; fi")
