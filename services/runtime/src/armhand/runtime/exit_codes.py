"""The exit status of every `armhand` command, the same for all of them (as `armhand --help`
says): scripts branch on it without parsing messages.

It lives in the runtime, the one layer every distribution (client, services, cell, tools)
depends on, so that a service's usage error exits exactly as a client command's does;
`armhand.client.cli.exit_codes` is the same module for the client's commands.

Which refusal is which: a service's refusal with the code `forbidden` (the caller's identity
is not accepted on that key, or someone else holds the device's motion lease) is "not
allowed", exit 3, like a router's access control, which answers a denied query with nothing
at all (to the client, no service). Every other refusal code (`bad_request`,
`out_of_range`, `unreachable`, `busy`, `not_ready`, `device_error`, `timeout`, `internal`)
is exit 1: the service is there and may be used, it would not do this."""

from __future__ import annotations

OK = 0
REFUSED = 1  # the service (or the device) refused the request; the reason is on stderr
USAGE = 2  # the command line or a file it names is unusable, or the command is not installed: nothing was sent
UNAVAILABLE = 3  # no service answers, or this identity is not allowed to ask
TIMEOUT = 4  # a service took the request but did not answer in time
INTERRUPTED = 130  # Ctrl-C (SIGINT), as shells report it

NOT_ALLOWED_CODES = frozenset({"forbidden"})  # refusal codes that mean "not allowed", exit 3

MEANINGS = {
    OK: "done",
    REFUSED: "refused by the service or the device (the reason is on stderr)",
    USAGE: "usage error: bad arguments, an unusable file, or a command not installed here; nothing was sent",
    UNAVAILABLE: "no service answers, or you are not allowed to use it (code forbidden, an ACL)",
    TIMEOUT: "the service took the request but did not answer in time",
    INTERRUPTED: "interrupted (Ctrl-C)",
}


def for_refusal(code: str) -> int:
    """The exit status for a service's refusal with `code`."""
    return UNAVAILABLE if code in NOT_ALLOWED_CODES else REFUSED


def summary() -> str:
    """The exit statuses as the help texts list them, one per line."""
    return "\n".join(f"  {status:>3}  {meaning}" for status, meaning in MEANINGS.items())


POINTER = "Exit status: 0 ok, 1 refused, 2 usage, 3 no service or not allowed, 4 timeout (`armhand --help`)."
