"""Publishers that stamp every message with v, seq, run and t."""

from __future__ import annotations

import time

import zenoh

from armhand.schemas import SCHEMA_VERSION, Message, encode


class StampedPublisher:
    """A declared Zenoh publisher whose messages carry the contract's stamp.

    ``reliable=True`` uses congestion control BLOCK: nothing is dropped under load (events,
    anything a recorder must keep). States use DROP so a slow subscriber never stalls a
    device loop; the next state supersedes a lost one anyway."""

    def __init__(self, session: zenoh.Session, key: str, run_id: str, *, reliable: bool = False) -> None:
        self.key = key
        self.run_id = run_id
        self.seq = 0
        self._publisher = session.declare_publisher(
            key,
            congestion_control=zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.RELIABLE,
        )

    def publish(self, message: Message) -> bytes:
        self.seq += 1
        message.v = SCHEMA_VERSION
        message.seq = self.seq
        message.run = self.run_id
        message.t = time.time()
        payload = encode(message)
        self._publisher.put(payload)
        return payload

    def undeclare(self) -> None:
        self._publisher.undeclare()
