"""`armhand record FILE.rrd`: the monitor's logging into a file, for experiments."""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from pathlib import Path

HELP = "record the cell into an .rrd file"
DESCRIPTION = """Record everything `armhand monitor` shows into FILE.rrd (open it with `rerun FILE.rrd`,
or read it from Python with rerun.chunk.RrdReader), and every message but camera images as
it came off the wire (under /wire), so `armhand replay FILE.rrd` can publish the run again
and `armhand export FILE.rrd --to run.mcap` can make a ROS 2 bag of it. Runs until --duration has passed or it
gets SIGINT / SIGTERM; either way the file is flushed and complete. At the end it prints
what it recorded: messages per key, publisher runs, and gaps found from `seq`.

  armhand record run1.rrd --duration 60
  armhand record run1.rrd & ... ; kill %1            # SIGTERM: the file is still complete"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from armhand.client.monitor.session import add_monitoring_arguments

    parser.add_argument("file", type=Path, metavar="FILE.rrd", help="the recording to write (overwritten)")
    add_monitoring_arguments(parser, batch_ms=500.0)


def run(args: argparse.Namespace) -> int:
    import rerun as rr
    import zenoh

    from armhand.client.monitor.session import monitor_cell, new_recording, settings_from_args
    from armhand.runtime import logs

    logs.configure(args.log_level)
    try:
        settings = settings_from_args(args)
        args.file.parent.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as error:
        print(f"armhand record: {error}", file=sys.stderr)
        return 2
    rec = new_recording(f"armhand record {args.file.name}")
    rec.set_sinks(rr.FileSink(args.file))
    started = time.monotonic()
    print(f"recording prefix {args.prefix!r} into {args.file}; Ctrl-C or SIGTERM to stop", file=sys.stderr, flush=True)
    try:
        pipeline = asyncio.run(monitor_cell(rec, args, settings, name="recorder"))
    except zenoh.ZError as error:
        print(f"armhand record: cannot open the Zenoh session: {error}", file=sys.stderr)
        return 1
    finally:
        rec.disconnect()  # writes the file's footer
    elapsed = time.monotonic() - started
    stats = pipeline.stats
    size = args.file.stat().st_size if args.file.exists() else 0
    print(f"recorded {stats.total_messages} messages in {elapsed:.1f} s into {args.file} ({size / 1e6:.2f} MB)")
    print(stats.table())
    if stats.total_missing:
        print(f"gaps: {stats.total_missing} message(s) missing by seq (lost before they reached the recorder)")
    return 0
