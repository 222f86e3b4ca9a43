"""`armhand monitor`: a live Rerun view of the cell."""

from __future__ import annotations

import argparse
import asyncio
import sys

HELP = "live Rerun view of the cell"
DESCRIPTION = """Show the cell live in Rerun: the arm and hand animated from their states (URDF from the
robot descriptions), the world, TOOL and palm frames, the commanded target and the tool's
trail, the cell's keep-out volumes and workspace (--envelope); plots of the 6 arm joints,
the 16 hand joints, speeds and overrides; events, refusals and alarms as a log with levels;
vision objects in the world and camera images.

Subscribes to P/arm/state, P/hand/state, P/arm|hand|coord/event, P/coord/state, P/vision/**.
Timelines: `time` (each publisher's t), `arm_seq`, `hand_seq`.

Sinks (several at once):
  --spawn              native viewer (the default when there is a display)
  --serve-web          web viewer on http://127.0.0.1:9090 (--bind 0.0.0.0 for the lab network)
  --viewer URL         a viewer on another machine (`rerun` there listens on 9876), e.g.
                       --viewer 192.168.1.20:9876. (Not --connect: that is the Zenoh endpoint.)
  --save FILE.rrd      a recording to open later with `rerun FILE.rrd`

  armhand monitor --serve-web --save run1.rrd --camera cam0=350,0,800,180,0,0"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from armhand.client.monitor.session import add_monitoring_arguments
    from armhand.client.monitor.sinks import add_sink_arguments

    add_sink_arguments(parser)
    add_monitoring_arguments(parser)


def run(args: argparse.Namespace) -> int:
    import zenoh

    from armhand.client.monitor.session import monitor_cell, new_recording, settings_from_args
    from armhand.client.monitor.sinks import SinkError, open_sinks
    from armhand.runtime import logs

    logs.configure(args.log_level)
    try:
        settings = settings_from_args(args)
    except (OSError, ValueError) as error:
        print(f"armhand monitor: {error}", file=sys.stderr)
        return 2
    rec = new_recording("armhand monitor")
    try:
        sinks = open_sinks(rec, args)
    except SinkError as error:
        print(f"armhand monitor: {error}", file=sys.stderr)
        return 2
    try:
        for line in sinks.described:
            print(f"logging to {line}", file=sys.stderr, flush=True)
        print(f"monitoring prefix {args.prefix!r}; Ctrl-C to stop", file=sys.stderr, flush=True)
        try:
            pipeline = asyncio.run(monitor_cell(rec, args, settings, name="monitor"))
        except zenoh.ZError as error:
            print(f"armhand monitor: cannot open the Zenoh session: {error}", file=sys.stderr)
            return 1
        finally:
            rec.disconnect()
        print(
            f"logged {pipeline.stats.total_messages} messages; missing by seq: {pipeline.stats.total_missing}",
            file=sys.stderr,
        )
    finally:
        sinks.close()
    return 0
