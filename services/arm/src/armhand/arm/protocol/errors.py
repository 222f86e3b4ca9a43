"""The two ways the R-protocol can go wrong, kept apart so callers can tell who is at fault."""

from __future__ import annotations

__all__ = ["LocalProtocolError", "RemoteProtocolError"]


class LocalProtocolError(ValueError):
    """We were asked to encode something the CR1 controller would reject (or misread).

    Raised before anything reaches the wire, so a refused command sends no byte.
    """


class RemoteProtocolError(ValueError):
    """The controller sent a line that does not fit the answer we expected (lost sync)."""
