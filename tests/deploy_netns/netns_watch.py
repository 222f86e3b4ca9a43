"""What a watching host sees, one JSON line per sample, stamped with time.monotonic() on arrival
(the clock is shared by every namespace, so the test can compare it with its own actions).

    python netns_watch.py ZENOH_CONFIG [--states] [--events] [--alive]

--states: P/arm/state and P/hand/state; --events: P/arm/event and P/hand/event; --alive:
liveliness tokens P/alive/* and P/lease/* (with history, so tokens already there are
reported). Prints {"ready": true} once everything is declared; SIGTERM closes the session."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time

import zenoh

from armhand.schemas import KeySpace, decode_plain

_print_lock = threading.Lock()


def emit(record: dict) -> None:
    line = json.dumps(record, default=str)
    with _print_lock:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


def on_message(sample: zenoh.Sample) -> None:
    t = time.monotonic()
    key = str(sample.key_expr)
    emit({"t": t, "key": key, "msg": decode_plain(sample.payload.to_bytes())})


def on_token(sample: zenoh.Sample) -> None:
    emit({"t": time.monotonic(), "key": str(sample.key_expr), "alive": sample.kind == zenoh.SampleKind.PUT})


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("zenoh_config")
    parser.add_argument("--states", action="store_true")
    parser.add_argument("--events", action="store_true")
    parser.add_argument("--alive", action="store_true")
    args = parser.parse_args()
    keys = KeySpace()
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    with zenoh.open(zenoh.Config.from_file(args.zenoh_config)) as session:
        declared = []
        if args.states:
            declared += [session.declare_subscriber(k, on_message) for k in (keys.arm_state, keys.hand_state)]
        if args.events:
            declared += [session.declare_subscriber(k, on_message) for k in (keys.arm_event, keys.hand_event)]
        if args.alive:
            liveliness = session.liveliness()
            declared += [
                liveliness.declare_subscriber(k, on_token, history=True) for k in (keys.alive("*"), keys.lease("*"))
            ]
        emit({"ready": True})
        stop.wait()
        for entity in declared:
            entity.undeclare()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
