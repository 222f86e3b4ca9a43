"""The kinematics service: the queryables `P/kin/arm/fk`, `arm/ik`, `arm/duration`, `hand/fk`,
`hand/ik` and `system/fk` over Zenoh.

The answers are the library's (`armhand.kinematics.queries`: stateless, batched, NaN rows for
unreachable batch items); this module only serves them and turns the library's
`OutOfRangeError` / `UnreachableError` into the refusals `out_of_range` / `unreachable`.
Shapes, types and NaN are refused `bad_request` by the schema decoder before any answer."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from armhand.kinematics import RV2A, Talos
from armhand.kinematics.errors import OutOfRangeError, UnreachableError
from armhand.kinematics.queries import KinematicsQueries
from armhand.runtime import Node, Refused


def refusing(handler: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """HANDLER with the library's two errors raised as the wire's refusals (same message)."""

    @functools.wraps(handler)
    def answer(request: Any) -> Any:
        try:
            return handler(request)
        except (OutOfRangeError, UnreachableError) as error:
            raise Refused(error.code, str(error)) from None

    return answer


class KinematicsService:
    def __init__(self, arm: RV2A | None = None, hand: Talos | None = None) -> None:
        self.queries = KinematicsQueries(arm, hand)

    def declare(self, node: Node) -> None:
        # Pure functions of the request: answered on Zenoh's thread, no event-loop hop.
        for query, (handler, kind) in self.queries.handlers().items():
            node.serve_pure(node.keys.kin(query), refusing(handler), kind)
