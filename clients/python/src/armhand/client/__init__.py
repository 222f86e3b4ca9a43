"""armhand client API: `Cell` (async) and `BlockingCell` (blocking), with `.arm`, `.hand`,
`.kin` and `.coord`. Commands answer with their reply structs (armhand.schemas); refusals
raise `Refused` (`.code`, `.message`)."""

from armhand.client.arm import ArmClient
from armhand.client.blocking import BlockingCell
from armhand.client.cell import Cell
from armhand.client.connection import UnexpectedReply
from armhand.runtime import NoService, Refused, RequestTimeout

Arm = ArmClient  # the toolbox's name for it

__all__ = ["Arm", "ArmClient", "BlockingCell", "Cell", "NoService", "Refused", "RequestTimeout", "UnexpectedReply"]
