"""Screenshots of a recording in the native viewer at a chosen moment: open the file, wait
until it is loaded, pause the `time` timeline there, let the viewer paint, and keep its own
screenshots (whole window, and the 3D view alone) under a size limit."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.experimental import ViewerClient

from armhand.client.monitor import entity_paths as paths

MAX_BYTES = 300_000


def open_recording(viewer: ViewerClient, recording: Path, timeout: float = 60.0) -> None:
    viewer.open(str(recording.resolve()))
    deadline = time.monotonic() + timeout
    while True:
        state = viewer.get_state()
        if state.recordings and not state.loading and state.active_recording:
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"the viewer did not load {recording} within {timeout:g} s")
        time.sleep(0.2)


def show_moment(viewer: ViewerClient, at_ns: int) -> None:
    viewer.set_time(paths.TIME, timestamp=np.datetime64(at_ns, "ns"), play_state="paused")


def save_screenshot(viewer: ViewerClient, path: Path, *, view_name: str | None = None, longest: int = 1600) -> int:
    """The whole viewer (or the view named `view_name`) into `path`, scaled down until the
    PNG is under MAX_BYTES; returns its size in bytes."""
    view_id = None
    if view_name is not None:
        view_id = next(v.view_id for v in viewer.get_state().views if v.name == view_name)
    while True:
        png = viewer.take_screenshot(view_id, max_size=longest)
        if len(png) < MAX_BYTES or longest <= 400:
            path.write_bytes(png)
            return len(png)
        longest = int(longest * 0.8)


def close_up(
    viewer: ViewerClient, port: int, *, eye: tuple[float, float, float], look_at: tuple[float, float, float]
) -> None:
    """Make the 3D view alone, seen from `eye` (metres, world frame), the active layout of
    the open recording: a blueprint sent for its application and recording ids."""
    _, application_id, recording_id = viewer.get_state().active_recording.split(":", 2)
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    rec.connect_grpc(f"rerun+http://127.0.0.1:{port}/proxy")
    scene = rrb.Spatial3DView(
        name="cell", origin="/", contents=[f"{paths.CELL}/**", "/world/**"],
        spatial_information=rrb.SpatialInformation(target_frame=paths.WORLD_FRAME, show_axes=False),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1),
        eye_controls=rrb.EyeControls3D(position=eye, look_target=look_at, eye_up=(0.0, 0.0, 1.0)),
    )  # fmt: skip
    rec.send_blueprint(rrb.Blueprint(scene, rrb.BlueprintPanel(state="hidden"), rrb.SelectionPanel(state="hidden"),
                                     rrb.TimePanel(state="hidden")), make_active=True)  # fmt: skip
    rec.flush()
    rec.disconnect()
