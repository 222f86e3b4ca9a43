"""Zenoh sessions for tests: loopback only, no multicast scouting."""

from __future__ import annotations

from armhand.runtime.zenoh_config import build_config


def listen_config(endpoint: str):
    return build_config(listen=[endpoint], multicast_scouting=False)


def connect_config(endpoint: str):
    return build_config(connect=[endpoint], multicast_scouting=False)


def cli_flags(endpoint: str, *, listen: bool = False) -> list[str]:
    return ["--listen" if listen else "--connect", endpoint, "--no-multicast-scouting"]
