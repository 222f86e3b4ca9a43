"""The native Rerun viewer on a machine with no display and no GPU: an Xvfb screen, Mesa's
software Vulkan (lavapipe) for wgpu, and the viewer's own screenshots through
`rerun.experimental.ViewerClient` (grabbing the X screen gives black: the viewer draws
through Vulkan, not into X's framebuffer)."""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from rerun.experimental import ViewerClient

from armhand.client.monitor.sinks import rerun_binary

LAVAPIPE_ICD_GLOB = "/usr/share/vulkan/icd.d/lvp_icd.*.json"
DEBIAN_PACKAGES = "xvfb mesa-vulkan-drivers libvulkan1 libgl1-mesa-dri"


class HeadlessViewerError(RuntimeError):
    pass


def software_vulkan_driver() -> str | None:
    found = sorted(glob.glob(LAVAPIPE_ICD_GLOB))
    return found[0] if found else None


def missing_parts() -> list[str]:
    """What this machine lacks to run the native viewer headless (empty: nothing)."""
    missing = []
    if shutil.which("Xvfb") is None:
        missing.append("Xvfb")
    if software_vulkan_driver() is None:
        missing.append(f"Mesa's software Vulkan driver ({LAVAPIPE_ICD_GLOB})")
    if not any(Path(d, "libvulkan.so.1").exists() for d in ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu",
                                                            "/usr/lib64", "/usr/lib")):  # fmt: skip
        missing.append("the Vulkan loader (libvulkan.so.1)")
    return missing


@contextlib.contextmanager
def virtual_screen(width: int = 1600, height: int = 1000, timeout: float = 15.0) -> Iterator[str]:
    """An Xvfb screen on a free display number (Xvfb picks it: -displayfd); yields ':N'.
    The screen is twice the size asked for: X puts the pointer in its middle, which is then
    outside a window of width x height at the corner, and no hover tooltip gets into a picture."""
    read_end, write_end = os.pipe()
    process = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_end), "-screen", "0", f"{2 * width}x{2 * height}x24", "-nolisten", "tcp"],
        pass_fds=(write_end,), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    os.close(write_end)
    try:
        number = _read_line(read_end, timeout)
        if not number:
            raise HeadlessViewerError(f"Xvfb did not start (exit status {process.poll()})")
        yield f":{number}"
    finally:
        os.close(read_end)
        _end(process)


@contextlib.contextmanager
def native_viewer(
    display: str, port: int, *, width: int = 1600, height: int = 1000, start_timeout: float = 60.0
) -> Iterator[ViewerClient]:
    """The rerun viewer on `display`, its gRPC server on 127.0.0.1:`port` (streams go to
    rerun+http://127.0.0.1:PORT/proxy); yields a ViewerClient once the viewer answers."""
    driver = software_vulkan_driver()
    if driver is None:
        raise HeadlessViewerError(f"no software Vulkan driver: apt-get install {DEBIAN_PACKAGES}")
    env = {**os.environ, "DISPLAY": display, "WGPU_BACKEND": "vulkan", "VK_ICD_FILENAMES": driver,
           "RERUN_APP_ONLY": "true"}  # fmt: skip
    env.pop("WAYLAND_DISPLAY", None)
    with tempfile.TemporaryFile() as log:
        process = subprocess.Popen(
            [str(rerun_binary()), "--port", str(port), "--bind", "127.0.0.1", "--window-size", f"{width}x{height}",
             "--hide-welcome-screen"],
            env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
        )  # fmt: skip
        try:
            yield _wait_answering(process, log, f"rerun+http://127.0.0.1:{port}/proxy", start_timeout)
        finally:
            _end(process)


def _wait_answering(process: subprocess.Popen, log, url: str, timeout: float) -> ViewerClient:
    deadline = time.monotonic() + timeout
    last_error: Exception | None = None
    while time.monotonic() < deadline:
        if process.poll() is not None:
            log.seek(0)
            lines = log.read().decode(errors="replace").strip().splitlines()
            raise HeadlessViewerError(f"the viewer exited: {lines[-1] if lines else process.returncode}")
        try:
            client = ViewerClient.connect(url)
            client.get_state()
            return client
        except Exception as error:  # not answering yet, in whatever way the SDK says it
            last_error = error
            time.sleep(0.2)
    raise HeadlessViewerError(f"the viewer did not answer at {url} within {timeout:g} s ({last_error})")


def _read_line(fd: int, timeout: float) -> str:
    import select

    text = b""
    deadline = time.monotonic() + timeout
    while not text.endswith(b"\n"):
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            return ""
        chunk = os.read(fd, 64)
        if not chunk:
            return ""
        text += chunk
    return text.decode().strip()


def _end(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
