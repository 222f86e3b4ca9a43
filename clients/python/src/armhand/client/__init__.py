"""armhand client API: `Cell` (async) and `BlockingCell` (blocking), with `.arm`, `.hand`
and `.kin`. Refusals raise `Refused` (`.code`, `.message`)."""

from armhand.client.blocking import BlockingCell
from armhand.client.cell import Cell
from armhand.runtime import NoService, Refused, RequestTimeout

__all__ = ["BlockingCell", "Cell", "NoService", "Refused", "RequestTimeout"]
