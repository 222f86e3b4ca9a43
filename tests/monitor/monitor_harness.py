"""The monitor in-process, logging into a file over real Zenoh on loopback; `monitored` adds
a SyntheticCell publishing ArmState / HandState / events like the device servers do."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from pathlib import Path

import rerun as rr

from armhand.client.monitor import record_command
from armhand.client.monitor.pipeline import LoggingPipeline
from armhand.client.monitor.session import monitor_cell, new_recording, settings_from_args
from armhand.runtime import Node
from armhand.runtime.zenoh_config import add_arguments as add_zenoh_arguments
from armhand.schemas import KeySpace
from armhand.tools.synthetic_cell import SyntheticCell
from tests.fixtures.zenoh_helpers import connect_config

PREFIX = "armhand-monitor-test"


def monitor_args(path: Path, *argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    record_command.add_arguments(parser)
    add_zenoh_arguments(parser)
    return parser.parse_args([str(path), "--no-multicast-scouting", *argv])


@dataclass
class Monitored:
    path: Path
    pipeline: LoggingPipeline
    publisher: SyntheticCell | None = None


async def wait_until(condition: Callable[[], bool], timeout: float = 10.0) -> None:
    async with asyncio.timeout(timeout):
        while not condition():
            await asyncio.sleep(0.01)


@contextlib.asynccontextmanager
async def monitor_running(tmp_path: Path, *argv: str, before_start=None, extra_sinks=()) -> AsyncIterator[Monitored]:
    """The monitor with these flags (prefix, Zenoh endpoints, ...), subscribed when this
    yields; on exit it stops, drains and flushes, and the recording file is complete."""
    path = tmp_path / "monitor.rrd"
    args = monitor_args(path, *argv)
    rec = new_recording("test")
    rec.set_sinks(rr.FileSink(path), *extra_sinks)
    stop = asyncio.Event()
    started: asyncio.Future = asyncio.get_running_loop().create_future()
    task = asyncio.create_task(monitor_cell(rec, args, settings_from_args(args), stop=stop,
                                            started=lambda p: started.set_result(p)))  # fmt: skip
    try:
        async with asyncio.timeout(20):
            pipeline = await started
        if before_start is not None:
            before_start(pipeline)
        yield Monitored(path, pipeline)
    finally:
        await asyncio.sleep(0.3)  # the last samples cross loopback
        stop.set()
        await task
        rec.disconnect()


@contextlib.asynccontextmanager
async def monitored(
    tmp_path: Path, endpoint: str, *argv: str, before_start=None, extra_sinks=()
) -> AsyncIterator[Monitored]:
    """The monitor listening on `endpoint` and a SyntheticCell connected to it, whose
    publishers already reach the monitor's subscribers when this yields."""
    async with monitor_running(tmp_path, "--prefix", PREFIX, "--listen", endpoint, *argv, before_start=before_start,
                               extra_sinks=extra_sinks) as m:
        node = await Node.open(connect_config(endpoint), KeySpace(PREFIX), "synthetic-cell")
        try:
            m.publisher = SyntheticCell(node)
            await m.publisher.wait_for_subscribers(10.0)
            yield m
            await asyncio.sleep(0.3)  # the last samples cross loopback before the publisher goes
        finally:
            node.close()
