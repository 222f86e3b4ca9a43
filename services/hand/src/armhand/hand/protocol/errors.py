"""What goes wrong at the SSC-32's wire, on either side of it."""

from __future__ import annotations

__all__ = ["LocalProtocolError", "RemoteProtocolError"]


class LocalProtocolError(ValueError):
    """We were asked to encode something the SSC-32 must never receive."""


class RemoteProtocolError(ValueError):
    """The controller sent bytes that do not fit the replies we expect (lost sync)."""
