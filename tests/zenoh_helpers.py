"""Zenoh sessions for tests: loopback only, no multicast scouting."""

from __future__ import annotations

import socket

from armhand.runtime.zenoh_config import build_config


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listen_config(endpoint: str):
    return build_config(listen=[endpoint], multicast_scouting=False)


def connect_config(endpoint: str):
    return build_config(connect=[endpoint], multicast_scouting=False)


def cli_flags(endpoint: str, *, listen: bool = False) -> list[str]:
    return ["--listen" if listen else "--connect", endpoint, "--no-multicast-scouting"]
