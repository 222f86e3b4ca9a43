"""The monitor's live view in a real browser: `armhand monitor --serve-web` serves the web
viewer and its gRPC stream, headless Chromium renders it with SwiftShader (WebGL, URL
parameter `renderer=webgl`), driven through the DevTools protocol in real time (the stream
needs real time; `--virtual-time-budget` does not give it). The page's screenshot must show
the cell in the 3D view, and the recording the page holds must have the cell's entities."""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys
import time

import pytest

from armhand.client.monitor import entity_paths as paths
from armhand.runtime import Node
from armhand.schemas import KeySpace
from armhand.tools.pictures import browser
from armhand.tools.synthetic_cell import SyntheticCell
from tests.fixtures.process_groups import OWN_GROUP, end_group
from tests.fixtures.zenoh_helpers import connect_config, free_port
from tests.viewer.pixels import picture_stats, region, rgb, shows_the_cell
from tests.viewer.still_cell import CAMERA_FLAG, missing_entities, publish_still_cell
from tests.viewer.web_viewer_page import (
    entity_paths_of,
    hide_canvas_once_started,
    recording_in_page,
    show_canvas,
    wait_for_timeline,
)

pytestmark = [
    pytest.mark.skipif(
        browser.chromium_binary() is None,
        reason="needs chromium (Debian: apt-get install chromium; .ci/run installs it)",
    ),
    pytest.mark.long,  # software WebGL: about 30 s on a quiet machine, minutes on a busy one
]

PREFIX = "armhand-web-viewer-test"
VIEWPORT = (800, 500)
# The 3D view in the default layout: the left three fifths, below the top bar and above the
# time panel.
SCENE = (0.0, 0.08, 0.58, 0.78)
URL_LINE = re.compile(r"logging to web viewer at (http://\S+)")


def start_monitor(endpoint: str, log_path) -> subprocess.Popen:
    with open(log_path, "wb") as log:
        return subprocess.Popen(
            [sys.executable, "-m", "armhand.client.cli.main", "monitor", "--serve-web", "--web-port", str(free_port()),
             "--grpc-port", str(free_port()), "--prefix", PREFIX, "--listen", endpoint, "--no-multicast-scouting",
             "--camera", CAMERA_FLAG],
            stdin=subprocess.DEVNULL, stdout=log, stderr=log, **OWN_GROUP,
        )  # fmt: skip


async def monitor_url(process: subprocess.Popen, log_path, timeout: float = 60.0) -> str:
    async with asyncio.timeout(timeout):
        while True:
            text = log_path.read_text(errors="replace")
            found = URL_LINE.search(text)
            if found:
                return found.group(1)
            if process.poll() is not None:
                raise AssertionError(f"armhand monitor --serve-web exited {process.returncode}:\n{text}")
            await asyncio.sleep(0.05)


def look_at(url: str, timeout: float = 240.0):
    """Open `url` in headless Chromium and give it real time: until the page has the hand's
    states (the last of what was published), then until its 3D view shows the cell (or
    `timeout`, a guard against hangs). Returns the screenshot, its statistics and what the
    page's recording lacks."""
    deadline = time.monotonic() + timeout
    with browser.headless_chromium(f"{url}&renderer=webgl", *VIEWPORT) as page:
        page.call("Emulation.setDeviceMetricsOverride", width=VIEWPORT[0], height=VIEWPORT[1], deviceScaleFactor=1,
                  mobile=False)  # fmt: skip
        hide_canvas_once_started(page, timeout)
        arrived = wait_for_timeline(page, paths.HAND_SEQ, deadline - time.monotonic())
        rrd = recording_in_page(page)
        missing = missing_entities(entity_paths_of(rrd)) if rrd else ["the recording"]
        if not arrived:
            missing.append(f"the {paths.HAND_SEQ} timeline")
        show_canvas(page)
        while True:
            shot = page.screenshot()
            stats = picture_stats(region(rgb(shot), *SCENE))
            if shows_the_cell(stats) or time.monotonic() > deadline:
                return shot, stats, missing


async def test_web_viewer_in_chromium_draws_the_monitored_cell(tmp_path, zenoh_endpoint):
    log_path = tmp_path / "monitor.log"
    process = start_monitor(zenoh_endpoint, log_path)
    try:
        url = await monitor_url(process, log_path)
        assert url.startswith("http://localhost:")
        node = await Node.open(connect_config(zenoh_endpoint), KeySpace(PREFIX), "synthetic-cell")
        try:
            await publish_still_cell(SyntheticCell(node), timeout=30.0)
            shot, stats, missing = await asyncio.to_thread(look_at, url)
        finally:
            node.close()
    finally:
        end_group(process)
    (tmp_path / "page.png").write_bytes(shot)
    assert not missing, f"the page's recording lacks {missing}"
    assert shows_the_cell(stats), f"the 3D view looks blank: {stats} (picture in {tmp_path / 'page.png'})"
