"""What a process costs at rest on this machine before any armhand code runs: the floor
under the figures of `armhand bench rest`.

Two stand-ins run next to the cell in the same window, each a bare asyncio process with
one Zenoh session (client mode, to the cell's router), like a service:
- `publish`: `rate` times a second writes a poll's request (64 bytes) to `cat` in another
  process, waits for them to come back as the hand server waits for the SSC-32's answer,
  and puts one payload of a HandState's size: the hand server's poll loop without a line
  protocol, calibration or state of its own;
- `subscribe`: receives the hand's states with a callback that does nothing, as the arm
  server, the coordinator and the simulated camera do to follow the hand.
A server's CPU at rest cannot go below its stand-in's: the difference is what armhand's
own code costs."""

from __future__ import annotations

import argparse
import asyncio
import json

import zenoh

STATE_BYTES = 310  # about a HandState as the hand server publishes it (msgpack)
REQUEST_BYTES = 64  # the hand server's poll request: QP for 16 servos and a Q


def _session(connect: str) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(config)


async def _publish(session: zenoh.Session, key: str, rate: float) -> None:
    publisher = session.declare_publisher(key)
    payload = bytes(STATE_BYTES)
    # `cat` stands in for the controller: another process that answers what it is sent.
    line = await asyncio.create_subprocess_exec("cat", stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE)
    assert line.stdin is not None and line.stdout is not None
    request = bytes(REQUEST_BYTES)
    loop = asyncio.get_running_loop()
    period = 1.0 / rate
    try:
        while True:
            started = loop.time()
            line.stdin.write(request)
            await line.stdout.readexactly(len(request))
            publisher.put(payload)
            await asyncio.sleep(max(0.0, period - (loop.time() - started)))
    finally:
        line.kill()


async def _subscribe(session: zenoh.Session, key: str) -> None:
    session.declare_subscriber(key, lambda _sample: None)
    await asyncio.Event().wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("role", choices=("publish", "subscribe"))
    parser.add_argument("--connect", required=True, help="the router's endpoint")
    parser.add_argument("--key", required=True)
    parser.add_argument("--rate", type=float, default=100.0, help="puts a second (publish)")
    args = parser.parse_args()
    session = _session(args.connect)
    try:
        work = _publish(session, args.key, args.rate) if args.role == "publish" else _subscribe(session, args.key)
        asyncio.run(work)
    except KeyboardInterrupt:
        pass
    finally:
        session.close()


__all__ = ["STATE_BYTES", "main"]

if __name__ == "__main__":
    main()
