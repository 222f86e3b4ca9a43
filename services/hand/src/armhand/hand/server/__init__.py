"""The hand device server on the runtime's skeleton: line, poller, model and ops, put
together in `device` (see its docstring for the keys and events)."""

from armhand.hand.server.device import HandServer
from armhand.hand.server.ops import DEFAULT_MS

__all__ = ["DEFAULT_MS", "HandServer"]
