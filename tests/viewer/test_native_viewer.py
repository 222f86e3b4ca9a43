"""The monitor's live view in the native Rerun viewer: the viewer runs on an Xvfb screen with
Mesa's software Vulkan, a real monitor (over Zenoh on loopback) streams a still cell into it,
and the viewer's own screenshot of its 3D view must show the cell, not a blank view."""

from __future__ import annotations

import asyncio
import time

import pytest
import rerun as rr

from armhand.tools.pictures import headless_viewer
from tests.fixtures.zenoh_helpers import free_port
from tests.monitor.monitor_harness import monitored, wait_until
from tests.viewer.pixels import picture_stats, rgb, shows_the_cell
from tests.viewer.still_cell import CAMERA_FLAG, MESSAGES, missing_entities, publish_still_cell

pytestmark = pytest.mark.skipif(
    bool(headless_viewer.missing_parts()),
    reason=f"needs {', '.join(headless_viewer.missing_parts())} (Debian: apt-get install "
    f"{headless_viewer.DEBIAN_PACKAGES}; .ci/run installs them)",
)


def entity_paths(viewer) -> set[str]:
    return {e.entity_path for e in viewer.get_recording_schema(paths_only=True).entities}


def wait_for_cell(viewer, timeout: float = 30.0) -> list[str]:
    """Until the viewer holds every part of the cell; returns what is still missing."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            missing = missing_entities(entity_paths(viewer))
        except ConnectionError:  # no recording open yet
            missing = ["the recording"]
        if not missing or time.monotonic() > deadline:
            return missing
        time.sleep(0.2)


async def test_native_viewer_draws_the_monitored_cell(tmp_path, zenoh_endpoint):
    port = free_port()
    with headless_viewer.virtual_screen() as display, headless_viewer.native_viewer(display, port) as viewer:
        sink = rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy")
        async with monitored(tmp_path, zenoh_endpoint, "--camera", CAMERA_FLAG, extra_sinks=(sink,)) as m:
            await publish_still_cell(m.publisher)
            await wait_until(lambda: m.pipeline.inbox.received >= MESSAGES)
            missing = await asyncio.to_thread(wait_for_cell, viewer)
            assert not missing, f"the viewer lacks {missing}"
            state = await asyncio.to_thread(viewer.get_state)
            view = next(v for v in state.views if v.view_class == "3D")
            assert view.name == "cell"
            shot = await asyncio.to_thread(viewer.take_screenshot, view.view_id, max_size=960)
    (tmp_path / "cell.png").write_bytes(shot)
    stats = picture_stats(rgb(shot))
    assert shows_the_cell(stats), f"the 3D view looks blank: {stats} (picture in {tmp_path / 'cell.png'})"
