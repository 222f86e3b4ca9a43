"""One monitoring session, shared by `armhand monitor` and `armhand record`: open a Zenoh
node, subscribe to the cell's keys, log into a Rerun recording until told to stop (a
signal, `--duration`), then log what is still waiting and flush the recording.

    Zenoh threads --Node.subscribe--> event loop --Inbox.put--> logging thread --> Rerun
"""

from __future__ import annotations

import argparse
import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from armhand.client.monitor.blueprint import cell_blueprint
from armhand.client.monitor.cameras import camera_flag, cameras_from_config, default_cameras
from armhand.client.monitor.envelope_logging import log_envelope
from armhand.client.monitor.event_logging import EventLogger
from armhand.client.monitor.inbox import Inbox, KeyRouter
from armhand.client.monitor.logging_sink import CellLogger
from armhand.client.monitor.pipeline import LoggingPipeline
from armhand.client.monitor.urdf_model import build_cell_model
from armhand.client.monitor.vision_logging import VisionLogger
from armhand.kinematics import RV2A, ArmDescription, HandDescription
from armhand.kinematics.envelope import Envelope, read_envelope
from armhand.runtime import Node
from armhand.runtime.stop_signals import set_on_stop_signals
from armhand.runtime.zenoh_config import config_from_args, keys_from_args

APPLICATION_ID = "armhand"
# How long the end of a session waits for its sinks: a file flushes at once; an unreachable
# viewer would otherwise hold the exit forever.
FLUSH_TIMEOUT_S = 5.0
_log = logging.getLogger("armhand.monitor")


@dataclass
class MonitorSettings:
    arm_description: Path | None = None
    hand_description: Path | None = None
    cameras: dict[str, np.ndarray] = field(default_factory=dict)
    batch_s: float = 0.1
    trail_points: int = 600
    joint_hz: float = 30.0
    image_slots: int = 2
    envelope: Envelope | None = None  # the cell's safety envelope to draw (None: the packaged one)


def add_monitoring_arguments(parser: argparse.ArgumentParser, *, batch_ms: float = 100.0) -> None:
    """The flags `armhand monitor` and `armhand record` share. A live view wants small
    batches (what arrived shows within `batch_ms`); a file wants large ones (each batch is
    a chunk per entity in the file, with its own overhead)."""
    group = parser.add_argument_group("what is logged")
    group.add_argument(
        "--duration", type=float, metavar="S", help="stop after S seconds (default: until Ctrl-C / SIGTERM)"
    )
    group.add_argument("--camera", type=camera_flag, action="append", default=[], metavar="NAME=X,Y,Z,A,B,C",
                       help="a camera's pose in the world (mm, deg), to draw its objects in the world (repeatable)")
    group.add_argument(
        "--arm-description", type=Path, metavar="FILE", help="arm description TOML (default: packaged rv2a.toml)"
    )
    group.add_argument(
        "--hand-description", type=Path, metavar="FILE", help="hand description TOML (default: packaged talos.toml)"
    )
    group.add_argument("--envelope", type=Path, metavar="FILE",
                       help="the cell's safety envelope to draw, TOML (default: the packaged envelope.toml; give the "
                            "file the arm server and coordinator use)")
    group.add_argument("--batch-ms", type=float, default=batch_ms, metavar="MS",
                       help=f"log what arrived every MS milliseconds, as one batch per entity (default {batch_ms:g})")
    group.add_argument("--trail", type=int, default=600, metavar="N", help="points in the tool's trail (default 600)")
    group.add_argument("--joint-hz", type=float, default=30.0, metavar="HZ",
                       help="log a moving joint's 3D transform at most HZ times a second (default 30; 0: at every "
                            "state). The plots always get every state.")


def settings_from_args(args: argparse.Namespace) -> MonitorSettings:
    cameras = default_cameras()
    cameras.update(cameras_from_config(args.config))
    cameras.update(dict(args.camera))
    return MonitorSettings(arm_description=args.arm_description, hand_description=args.hand_description,
                           cameras=cameras, batch_s=max(0.005, args.batch_ms / 1000.0), trail_points=args.trail,
                           joint_hz=args.joint_hz, envelope=read_envelope(args.envelope))  # fmt: skip


def new_recording(name: str) -> rr.RecordingStream:
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.send_recording_name(name)
    return rec


async def monitor_cell(rec: rr.RecordingStream, args: argparse.Namespace, settings: MonitorSettings, *,
                       name: str = "monitor", stop: asyncio.Event | None = None,
                       started: Callable[[LoggingPipeline], None] | None = None) -> LoggingPipeline:
    """Log the cell into `rec` until `stop` is set or `args.duration` has passed (SIGINT and
    SIGTERM set `stop`). `started(pipeline)` is called once the subscriptions are declared.
    Returns the pipeline, whose `stats` say what arrived."""
    stop = stop or asyncio.Event()
    remove_signal_handlers = set_on_stop_signals(stop)
    arm_description = ArmDescription.from_file(settings.arm_description) if settings.arm_description else None
    hand_description = HandDescription.from_file(settings.hand_description) if settings.hand_description else None
    model = build_cell_model(arm_description, hand_description)
    events = EventLogger(rec)
    cell = CellLogger(rec, model, trail_points=settings.trail_points, joint_hz=settings.joint_hz, note=events.note)
    vision = VisionLogger(rec, settings.cameras, events.note)
    cell.log_static()
    log_envelope(rec, settings.envelope if settings.envelope is not None else read_envelope())
    vision.log_camera_frames()
    rec.send_blueprint(cell_blueprint())
    router = KeyRouter(keys_from_args(args))
    inbox = Inbox(router, image_slots=settings.image_slots)
    pipeline = LoggingPipeline(inbox, cell, events, vision, arm=RV2A(arm_description), interval_s=settings.batch_s)
    pipeline.start()
    node: Node | None = None
    try:
        node = await Node.open(config_from_args(args), router.keys, name)
        for key in router.subscriptions():
            node.subscribe(key, inbox.put)
        # After the subscriptions, on the same link: whoever sees P/alive/<name> (the demo,
        # before its first move) knows this monitor already receives everything.
        node.declare_alive(name)
        if started is not None:
            started(pipeline)
        try:
            async with asyncio.timeout(args.duration):
                await stop.wait()
        except TimeoutError:
            pass
    finally:
        if node is not None:
            node.close()  # no sample is handed over after this ...
        await asyncio.sleep(0)  # ... and those already handed to the loop reach the inbox
        await asyncio.sleep(0)
        await asyncio.to_thread(pipeline.stop)
        try:
            await asyncio.to_thread(rec.flush, timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as error:  # a viewer that is gone or too slow must not hold up the exit
            _log.warning(
                "a viewer did not take everything within %.0f s (%s); files are complete", FLUSH_TIMEOUT_S, error
            )
        remove_signal_handlers()
    return pipeline
