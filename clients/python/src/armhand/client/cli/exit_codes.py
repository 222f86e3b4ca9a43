"""The exit status of every `armhand` command, the same for all of them (as `armhand --help`
says): scripts branch on it without parsing messages.

The values are defined once, in `armhand.runtime.exit_codes` (the layer the services share
with the client, so `armhand serve ...` exits as `armhand arm ...` does); this is that module
under the client's command-line package."""

from __future__ import annotations

from armhand.runtime.exit_codes import (
    INTERRUPTED,
    MEANINGS,
    NOT_ALLOWED_CODES,
    OK,
    POINTER,
    REFUSED,
    TIMEOUT,
    UNAVAILABLE,
    USAGE,
    for_refusal,
    summary,
)

__all__ = ["INTERRUPTED", "MEANINGS", "NOT_ALLOWED_CODES", "OK", "POINTER", "REFUSED", "TIMEOUT", "UNAVAILABLE",
           "USAGE", "for_refusal", "summary"]
