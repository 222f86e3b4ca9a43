"""Service plumbing shared by every armhand process: Zenoh session from flags, the asyncio
bridge (subscriptions, queryables, requests), stamped publishers, liveliness, shutdown,
structured logs."""

from armhand.runtime.errors import NoService, Refused, RequestTimeout
from armhand.runtime.node import Node
from armhand.runtime.publisher import StampedPublisher
from armhand.runtime.service import run_service

__all__ = ["NoService", "Node", "Refused", "RequestTimeout", "StampedPublisher", "run_service"]
