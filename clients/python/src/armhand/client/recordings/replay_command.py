"""`armhand replay RUN.rrd`: a recording's states, events and detections published again."""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from pathlib import Path

from armhand.client.recordings.replay_keys import published_list

REPLAY_PREFIX = "armhand-replay"
PROGRESS_EVERY_S = 2.0

HELP = "publish a recording's states, events and detections again on Zenoh"
DESCRIPTION = f"""Publish the messages of RUN.rrd (written by `armhand record` or `armhand monitor --save`)
on their keys again, at the pace the recorder received them: a monitor, a vision client or a
script can be developed against a recorded run without the cell.

Published (P: the prefix): {published_list()};
each message's bytes as recorded, so it carries its recorded run, seq and t. Never published: command keys (P/*/cmd/**),
motion leases, liveliness tokens and kinematics queries; such keys in a recording are left
out and named on stderr. Camera images are not in a recording's raw messages, so not replayed.

The prefix P is {REPLAY_PREFIX!r} unless --prefix is given (ARMHAND_PREFIX is not used): a replay
cannot reach a live cell by accident. To publish under a live cell's prefix, name it:
--prefix armhand.

--loop starts over at the end, continuing each publisher's seq and moving t forward by the
recording's length, so subscribers see one continuous stream (no restart, no gap).
Progress goes to stderr; Ctrl-C stops it (exit 0).

  armhand replay run1.rrd                          # under armhand-replay, once
  armhand monitor --prefix armhand-replay &        # ... watched by a monitor
  armhand replay run1.rrd --rate 4 --loop
  armhand replay run1.rrd --prefix armhand         # onto the live cell's keys"""


class _StoreWithReplayPrefix(argparse.Action):
    """argparse's plain store, except that the shared --prefix flag (added to every command
    after this one's own flags) defaults to REPLAY_PREFIX here, not to the live cell's
    prefix or ARMHAND_PREFIX: a replay reaches a live cell only when told so."""

    def __init__(self, option_strings, dest, **kwargs) -> None:
        if "--prefix" in option_strings:
            kwargs["default"] = REPLAY_PREFIX
            kwargs["help"] = (f"key prefix to publish under (default {REPLAY_PREFIX}, which no cell uses; "
                              "ARMHAND_PREFIX is not used here)")
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        setattr(namespace, self.dest, values)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # Every plain-stored option of this parser, --prefix too, is made by this class.
    parser.register("action", None, _StoreWithReplayPrefix)
    parser.add_argument("file", type=Path, metavar="RUN.rrd",
                        help="the recording to publish (- : read it from standard input)")
    parser.add_argument("--rate", type=float, default=1.0, metavar="X",
                        help="X times the recorded pace (default 1; 2 is twice as fast, 0.5 half)")
    parser.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    parser.add_argument("--wait", type=float, default=2.0, metavar="S",
                        help="wait up to S seconds for a subscriber on every key before the first message "
                             "(default 2; 0: do not wait)")


def run(args: argparse.Namespace) -> int:
    import zenoh

    from armhand.client.cli import exit_codes
    from armhand.client.recordings.replay_keys import publishable, why_not
    from armhand.client.recordings.rrd_rows import RecordingError
    from armhand.client.recordings.wire_recording import read_wire
    from armhand.schemas import DEFAULT_PREFIX, KeySpace

    prefix = args.prefix
    try:
        KeySpace(prefix)
        if not (args.rate > 0 and args.rate < float("inf")):
            raise ValueError(f"--rate {args.rate:g} is not a pace; give a number above 0 (1: as recorded)")
        if args.wait < 0:
            raise ValueError(f"--wait {args.wait:g} is negative; give seconds >= 0")
        recording = read_wire(args.file)
    except (RecordingError, ValueError) as error:
        print(f"armhand replay: {error}", file=sys.stderr)
        return exit_codes.USAGE
    skipped: dict[str, int] = {}
    messages = []
    for message in recording.messages:
        if publishable(message.key):
            messages.append(message)
        else:
            skipped[message.key] = skipped.get(message.key, 0) + 1
    for key, count in sorted(skipped.items()):
        print(f"armhand replay: not publishing {count} message(s) on {recording.prefix}/{key}: {why_not(key)} "
              f"(published: {published_list()})", file=sys.stderr)
    if not messages:
        print(f"armhand replay: {args.file} holds no states, events or detections to publish", file=sys.stderr)
        return exit_codes.USAGE
    if prefix == DEFAULT_PREFIX or prefix == recording.prefix:
        print(f"armhand replay: publishing under {prefix!r}, which a live cell may use", file=sys.stderr)
    try:
        return asyncio.run(_replay(args, prefix, recording, messages))
    except zenoh.ZError as error:
        print(f"armhand replay: cannot open the Zenoh session: {error}", file=sys.stderr)
        return exit_codes.UNAVAILABLE


async def _replay(args: argparse.Namespace, prefix: str, recording, messages) -> int:
    from armhand.client.cli import exit_codes
    from armhand.client.recordings.replay import RawPublishers, ReplayProgress, replay, wait_for_subscribers
    from armhand.runtime import Node
    from armhand.runtime.stop_signals import set_on_stop_signals
    from armhand.runtime.zenoh_config import config_from_args
    from armhand.schemas import KeySpace

    stop = asyncio.Event()
    remove_signal_handlers = set_on_stop_signals(stop)
    progress = ReplayProgress()
    node: Node | None = None
    publishers: RawPublishers | None = None
    reporter = asyncio.create_task(_report(progress, recording.duration_s, len(messages)))
    try:
        node = await Node.open(config_from_args(args), KeySpace(prefix), "replay")
        publishers = RawPublishers(node.session, sorted({f"{prefix}/{m.key}" for m in messages}))
        node.declare_alive("replay")
        keys = ", ".join(sorted({m.key for m in messages}))
        print(f"armhand replay: {len(messages)} messages, {recording.duration_s:.1f} s recorded under "
              f"{recording.prefix!r}, onto {prefix!r} at {args.rate:g}x{' in a loop' if args.loop else ''} "
              f"({keys})", file=sys.stderr, flush=True)
        if args.wait > 0 and not await wait_for_subscribers(publishers, args.wait):
            print(f"armhand replay: no subscriber on some keys after {args.wait:g} s; publishing anyway",
                  file=sys.stderr, flush=True)
        progress.started = time.monotonic()  # the replay's own time starts with its first message
        await replay(messages, publishers.put, prefix=prefix, rate=args.rate, loop=args.loop, stop=stop,
                     progress=progress)
    finally:
        reporter.cancel()
        if publishers is not None:
            publishers.undeclare()
        if node is not None:
            node.close()
        remove_signal_handlers()
    print(_progress_line(progress, recording.duration_s, len(messages), final=True), file=sys.stderr, flush=True)
    return exit_codes.OK


async def _report(progress, duration_s: float, per_pass: int) -> None:
    while True:
        await asyncio.sleep(PROGRESS_EVERY_S)
        print(_progress_line(progress, duration_s, per_pass), file=sys.stderr, flush=True)


def _progress_line(progress, duration_s: float, per_pass: int, *, final: bool = False) -> str:
    head = "replayed" if final else "replaying"
    pass_text = f"pass {progress.passes}, " if progress.passes > 1 else ""
    return (f"armhand replay: {head} {pass_text}{progress.recorded_s:.1f} / {duration_s:.1f} s of the recording, "
            f"{progress.published} messages ({per_pass} a pass) in {progress.elapsed_s:.1f} s")
