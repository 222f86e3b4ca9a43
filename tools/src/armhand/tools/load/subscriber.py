"""One subscriber of the load test (`armhand bench load`), as its own process:

    python -m armhand.tools.load.subscriber --prefix P --connect tcp/127.0.0.1:PORT

It subscribes to every state and event of the cell (P/*/state, P/*/event) through the
same asyncio bridge the clients use, and tallies each key by its stamps. Protocol on its
standard streams: prints `ready` once it has seen an arm and a hand state; a line `go` on
stdin starts the counted window (the tallies restart); end of stdin ends it, and it prints
one JSON line {key: tally summary}."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time

import msgspec
import zenoh

from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace
from armhand.tools.load.seq_tally import SeqTally


class Stamp(msgspec.Struct):
    """The contract's stamp of every publication; the rest of the message is skipped."""

    seq: int
    run: str
    t: float


_STAMP = msgspec.msgpack.Decoder(Stamp)


class StreamCounter:
    def __init__(self) -> None:
        self.tallies: dict[str, SeqTally] = {}
        self.undecodable = 0

    def on_sample(self, key: str, payload: bytes) -> None:  # on the event loop
        now = time.time()
        try:
            stamp = _STAMP.decode(payload)
        except (msgspec.DecodeError, msgspec.ValidationError):
            self.undecodable += 1
            return
        self.tallies.setdefault(key, SeqTally()).see(stamp.seq, stamp.run, stamp.t, now)

    def restart(self) -> None:
        self.tallies.clear()
        self.undecodable = 0

    def report(self) -> dict:
        return {
            "keys": {key: tally.summary() for key, tally in sorted(self.tallies.items())},
            "undecodable": self.undecodable,
        }


async def _open_when_router_is_up(config, keys: KeySpace, timeout: float) -> Node:
    """The subscribers start while the cell does; the router may not be listening yet."""
    async with asyncio.timeout(timeout):
        while True:
            try:
                return await Node.open(config, keys, "load-subscriber")
            except zenoh.ZError:
                await asyncio.sleep(0.1)


async def _run(args: argparse.Namespace) -> int:
    keys = KeySpace(args.prefix)
    config = build_config(connect=args.connect, multicast_scouting=False, mode="client")
    node = await _open_when_router_is_up(config, keys, args.ready_timeout)
    counter = StreamCounter()
    loop = asyncio.get_running_loop()
    try:
        node.subscribe(f"{args.prefix}/*/state", counter.on_sample)
        node.subscribe(f"{args.prefix}/*/event", counter.on_sample)
        async with asyncio.timeout(args.ready_timeout):
            while not {keys.arm_state, keys.hand_state} <= counter.tallies.keys():
                await asyncio.sleep(0.05)
        print("ready", flush=True)
        # stdin is read in a worker thread: a blocking read must not hold the event loop.
        while (line := await loop.run_in_executor(None, sys.stdin.readline)) and line.strip() != "go":
            pass
        counter.restart()
        while await loop.run_in_executor(None, sys.stdin.readline):
            pass
        report = counter.report()
    finally:
        node.close()
    print(json.dumps(report), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--prefix", required=True)
    parser.add_argument("--connect", action="append", required=True, metavar="ENDPOINT")
    parser.add_argument("--ready-timeout", type=float, default=60.0)
    return asyncio.run(_run(parser.parse_args(argv)))


if __name__ == "__main__":
    sys.exit(main())
