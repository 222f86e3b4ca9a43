"""Round trip of the kinematics service next to a raw Zenoh get/reply echo, same run.

Both servers run as their own processes on loopback (as they would in the lab); one
client times sequential requests to each through the same request path. The echo
replies from Zenoh's callback thread with the query's own payload: the transport's floor.
"""

from __future__ import annotations

import asyncio
import os
import socket
import subprocess
import sys
import time

import numpy as np
import zenoh

from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace, encode

PREFIX = "armhand-bench"
ECHO_KEY = f"{PREFIX}/echo"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve_echo(endpoint: str) -> None:
    """A raw Zenoh queryable answering every query with its payload (no asyncio)."""
    config = build_config(listen=[endpoint], multicast_scouting=False)
    with zenoh.open(config) as session:

        def on_query(query: zenoh.Query) -> None:
            with query:
                query.reply(query.key_expr, query.payload.to_bytes() if query.payload else b"")

        session.declare_queryable(ECHO_KEY, on_query)
        print("ready", flush=True)
        sys.stdin.read()  # until the parent closes our stdin


def _spawn(argv: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
    )


async def _measure(kin_endpoint: str, echo_endpoint: str, count: int) -> list[dict]:
    config = build_config(connect=[kin_endpoint, echo_endpoint], multicast_scouting=False)
    node = await Node.open(config, KeySpace(PREFIX), "bench")
    keys = node.keys
    fk_body = encode({"q": [10.0, 20.0, 100.0, 5.0, 40.0, 15.0]})
    ik_body = encode({"target": [350.0, 50.0, 500.0, 180.0, 0.0, 170.0]})
    targets = (
        ("raw zenoh echo", ECHO_KEY, ik_body),
        ("kin/arm/fk", keys.kin("arm/fk"), fk_body),
        ("kin/arm/ik", keys.kin("arm/ik"), ik_body),
    )
    times = np.empty((len(targets), count))
    try:
        await asyncio.sleep(0.5)
        for _, key, body in targets:  # warm both ends
            for _ in range(200):
                await node.request(key, body)
        # Interleaved, so that drift in machine load hits every row alike.
        for i in range(count):
            for row, (_, key, body) in enumerate(targets):
                start = time.perf_counter()
                await node.request(key, body)
                times[row, i] = time.perf_counter() - start
    finally:
        node.close()
    rows = [
        {
            "query": name,
            "n": count,
            "p50_us": float(np.percentile(t, 50) * 1e6),
            "p99_us": float(np.percentile(t, 99) * 1e6),
        }
        for (name, _, _), t in zip(targets, times, strict=True)
    ]
    floor = rows[0]["p50_us"]
    for row in rows:
        row["x_echo_p50"] = row["p50_us"] / floor
    return rows


def run_service_bench(count: int = 2000) -> list[dict]:
    kin_endpoint = f"tcp/127.0.0.1:{_free_port()}"
    echo_endpoint = f"tcp/127.0.0.1:{_free_port()}"
    kin = _spawn([sys.executable, "-m", "armhand.client.cli.main", "serve", "kin", "--prefix", PREFIX,
                  "--listen", kin_endpoint, "--no-multicast-scouting", "--log-level", "warning"])
    echo = _spawn([sys.executable, "-m", "armhand.tools.bench.kin_service", "--echo", echo_endpoint])
    try:
        if echo.stdout.readline().strip() != "ready":
            raise RuntimeError("the echo server did not start")
        return asyncio.run(_wait_for_kin_then_measure(kin_endpoint, echo_endpoint, count))
    finally:
        for process in (kin, echo):
            process.stdin.close()
            process.terminate()
            process.wait(10)


async def _wait_for_kin_then_measure(kin_endpoint: str, echo_endpoint: str, count: int) -> list[dict]:
    config = build_config(connect=[kin_endpoint], multicast_scouting=False)
    deadline = time.monotonic() + 60
    while True:  # the service compiles/loads its kernels before it declares anything
        try:
            probe = await Node.open(config, KeySpace(PREFIX), "probe")
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)
            continue
        alive = await probe.alive(f"{PREFIX}/alive/kin", timeout=0.5)
        probe.close()
        if alive:
            break
        if time.monotonic() > deadline:
            raise RuntimeError("the kinematics service did not come up within 60 s")
        await asyncio.sleep(0.2)
    return await _measure(kin_endpoint, echo_endpoint, count)


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'query':<16} {'n':>6} {'p50 µs':>9} {'p99 µs':>9} {'p50 / echo':>11}"]
    for r in rows:
        lines.append(f"{r['query']:<16} {r['n']:>6} {r['p50_us']:>9.1f} {r['p99_us']:>9.1f} {r['x_echo_p50']:>11.2f}")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--echo":
        serve_echo(sys.argv[2])
    else:
        print(format_rows(run_service_bench()))
