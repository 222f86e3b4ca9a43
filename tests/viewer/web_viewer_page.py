"""The Rerun web viewer as a browser shows it, read back through the DevTools protocol: the
page's screenshot, the viewer's own state, and the recording the page itself holds (its
WebHandle's `save_recording`), so a test sees what reached the browser, not what was sent.

Drawing with SwiftShader is what costs here: while the recording streams in, every batch
makes the viewer draw a frame in software, and on a busy 2-core machine the stream then
took minutes. The canvas is hidden (the page's own `hide_canvas`) until the data is in, and
shown again for the screenshot."""

from __future__ import annotations

import base64
import tempfile
import time
from pathlib import Path

from rerun.chunk import RrdReader

from armhand.tools.pictures.browser import BrowserError, evaluate
from armhand.tools.pictures.devtools import DevTools

# Bytes to base64 in slices: String.fromCharCode with a whole recording overflows the stack.
_SAVE_RECORDING = """(async () => {
  const bytes = await window._handle.save_recording();
  let text = "";
  for (let i = 0; i < bytes.length; i += 0x8000) text += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(text);
})()"""
# The viewer's state (a protobuf message) names the recording's timelines as plain strings.
_HAS_TIMELINE = """(async (name) => {
  if (!window._handle) return false;
  const state = new TextDecoder("latin1").decode(await window._handle.viewer_state());
  return state.includes(name);
})"""


def hide_canvas_once_started(page: DevTools, timeout: float) -> None:
    """Until the viewer's handle exists, then hide its canvas."""
    deadline = time.monotonic() + timeout
    while not evaluate(page, "Boolean(window._handle && window.hide_canvas && (window.hide_canvas(), true))"):
        if time.monotonic() > deadline:
            raise BrowserError(f"the web viewer did not start within {timeout:g} s")
        time.sleep(0.2)


def wait_for_timeline(page: DevTools, name: str, timeout: float) -> bool:
    """Until the page's recording has the timeline `name` (data stamped on it arrived)."""
    deadline = time.monotonic() + timeout
    while not evaluate(page, f"{_HAS_TIMELINE}({name!r})"):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.3)
    return True


def show_canvas(page: DevTools) -> None:
    evaluate(page, "window.show_canvas()")


def recording_in_page(page: DevTools) -> bytes | None:
    """The page's active recording as .rrd bytes; None while it has none (still loading)."""
    try:
        return base64.b64decode(evaluate(page, _SAVE_RECORDING, timeout=60.0))
    except BrowserError:  # "No active recording to save"
        return None


def entity_paths_of(rrd: bytes) -> set[str]:
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "page.rrd"
        path.write_bytes(rrd)
        reader = RrdReader(path)
        if not reader.recordings():  # the page has only made its blueprint yet
            return set()
        return {chunk.entity_path for chunk in reader.stream().to_chunks()}
