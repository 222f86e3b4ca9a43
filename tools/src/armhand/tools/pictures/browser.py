"""Headless Chromium (Debian's `chromium`) with SwiftShader's software GPU, driven through
the DevTools protocol: the web viewer renders here only with WebGL on SwiftShader (URL
parameter `renderer=webgl`), and only when its gRPC stream is given real time, which
`--virtual-time-budget` does not do."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

from armhand.tools.pictures.devtools import DevTools

CHROMIUM_NAMES = ("chromium", "chromium-browser")
SOFTWARE_GPU_FLAGS = ("--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader")
_LISTENING = re.compile(r"DevTools listening on (ws://\S+)")


class BrowserError(RuntimeError):
    pass


def chromium_binary() -> str | None:
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


@contextlib.contextmanager
def headless_chromium(
    url: str = "about:blank", width: int = 1600, height: int = 1000, start_timeout: float = 30.0
) -> Iterator[DevTools]:
    """A headless Chromium opening `url`, and a DevTools connection to its page. The page
    is opened by the command line rather than Page.navigate: a navigation to another site
    can move the page to a new renderer and leave the connection on a detached target.
    The browser and its profile are gone when this exits."""
    binary = chromium_binary()
    if binary is None:
        raise BrowserError("no chromium on PATH (Debian: apt-get install chromium)")
    # Chromium's child processes may still write to the profile while they go down.
    with tempfile.TemporaryDirectory(prefix="armhand-chromium-", ignore_cleanup_errors=True) as profile:
        log_path = Path(profile) / "chromium.log"
        with open(log_path, "wb") as log:
            process = subprocess.Popen(
                [binary, *SOFTWARE_GPU_FLAGS, "--remote-debugging-port=0", "--remote-allow-origins=*",
                 f"--user-data-dir={profile}/data", f"--window-size={width},{height}", "--hide-scrollbars",
                 "--no-first-run", "--mute-audio", url],
                stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
            )  # fmt: skip
        try:
            browser_url = _wait_listening(process, log_path, start_timeout)
            with DevTools.connect(_page_url(browser_url, start_timeout)) as page:
                page.call("Page.enable")
                yield page
        finally:
            _end_group(process)


def _end_group(process: subprocess.Popen) -> None:
    """The browser and its renderer, GPU and utility processes (one process group)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGTERM)
    try:
        process.wait(10)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def _wait_listening(process: subprocess.Popen, log_path: Path, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = log_path.read_text(errors="replace")
        found = _LISTENING.search(text)
        if found:
            return found.group(1)
        if process.poll() is not None:
            last = text.strip().splitlines()[-1:] or [f"exit status {process.returncode}"]
            raise BrowserError(f"chromium did not start: {last[0]}")
        time.sleep(0.05)
    raise BrowserError(f"chromium did not open its DevTools port within {timeout:g} s")


def _page_url(browser_url: str, timeout: float) -> str:
    """The DevTools URL of the browser's first page (the browser URL itself controls the browser)."""
    host_port = browser_url.split("/")[2]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with urllib.request.urlopen(f"http://{host_port}/json/list", timeout=5) as answer:
            pages = [t for t in json.load(answer) if t.get("type") == "page"]
        if pages:
            return pages[0]["webSocketDebuggerUrl"]
        time.sleep(0.05)
    raise BrowserError("chromium shows no page to drive")


def evaluate(page: DevTools, expression: str, timeout: float = 30.0):
    """The value of a JavaScript expression in the page (a promise is awaited); raises
    BrowserError with the page's message when it throws."""
    answer = page.call("Runtime.evaluate", timeout, expression=expression, returnByValue=True, awaitPromise=True)
    if "exceptionDetails" in answer:
        details = answer["exceptionDetails"]
        raise BrowserError(details.get("exception", {}).get("description") or details.get("text", "error"))
    return answer.get("result", {}).get("value")


def render_page(html: Path, png: Path, width: int, height: int, timeout: float = 120.0) -> None:
    """A static page (no script that needs time) to a PNG of width x height CSS pixels."""
    binary = chromium_binary()
    if binary is None:
        raise BrowserError("no chromium on PATH (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="armhand-chromium-", ignore_cleanup_errors=True) as profile:
        done = subprocess.run(
            [binary, *SOFTWARE_GPU_FLAGS, f"--user-data-dir={profile}", f"--screenshot={png}",
             f"--window-size={width},{height}", "--hide-scrollbars", "--no-first-run", html.resolve().as_uri()],
            stdin=subprocess.DEVNULL, capture_output=True, timeout=timeout, start_new_session=True,
        )  # fmt: skip
    if done.returncode != 0 or not png.exists():
        lines = done.stderr.decode(errors="replace").strip().splitlines()
        raise BrowserError(f"chromium did not render {html}: {lines[-1] if lines else done.returncode}")
