"""A minimal service built on the runtime, for process-level tests (liveliness, SIGTERM)."""

from __future__ import annotations

import argparse
import asyncio
import sys

from armhand.runtime import Refused, run_service, zenoh_config
from armhand.schemas.common import Command


class Echo(Command, tag="echo"):
    text: str


class Refuse(Command, tag="refuse"):
    pass


async def main(node, stop: asyncio.Event) -> None:
    async def handle(command):
        if isinstance(command, Refuse):
            raise Refused("busy", "always busy")
        return {"text": command.text}

    node.serve(f"{node.keys.prefix}/echo", handle, Echo | Refuse, ops=("echo", "refuse"))
    print("ready", flush=True)
    await stop.wait()


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    zenoh_config.add_arguments(parser)
    sys.exit(run_service(parser.parse_args(), "echo", main))
