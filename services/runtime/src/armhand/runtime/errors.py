"""Exceptions that cross the wire: a handler raises Refused to refuse a command; a
requester gets Refused, NoService or RequestTimeout back and can tell them apart."""

from __future__ import annotations

from armhand.schemas import ERROR_CODES


class Refused(Exception):
    """The command was refused (reply_err with a code); nothing moved."""

    def __init__(self, code: str, message: str) -> None:
        if code not in ERROR_CODES:
            raise ValueError(f"unknown error code {code!r}")
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


class NoService(Exception):
    """Nobody serves that key: the service is not running or not reachable."""


class RequestTimeout(Exception):
    """The service exists but gave no answer within the timeout."""
