"""Regenerate every picture of the README and docs into docs/pictures/, from the real
program:

    uv run python -m armhand.tools.pictures            # from the workspace root

  demo-viewer.png   the native Rerun viewer on a fresh demo recording (the pick-and-place
                    on simulators, as `armhand demo` runs it), paused halfway through the
                    `transfer` step, when the hand carries the cube
  demo-cell.png     the same moment, the 3D view alone
  lab-topology.png  (and .svg) the lab drawn from deploy/roster.toml
  step-times.png    (and .svg) predicted against measured time per step of that demo run,
                    from the coordinator's last coord/state (`step_times`)

Renderers: the viewer pictures come from the native viewer under Xvfb with Mesa's software
Vulkan (lavapipe), each taken by the viewer itself (grabbing the X screen gives black); the
diagrams are SVG written here and rendered to PNG by headless Chromium (SwiftShader). Needs
on Debian: apt-get install xvfb mesa-vulkan-drivers libvulkan1 libgl1-mesa-dri chromium.
"""

from __future__ import annotations

import argparse
import asyncio
import re
import sys
import tempfile
from pathlib import Path

from armhand.tools.pictures import browser, headless_viewer
from armhand.tools.pictures.demo_run import record_demo, step_middle_ns
from armhand.tools.pictures.step_times import step_times_svg
from armhand.tools.pictures.svg import write_page
from armhand.tools.pictures.topology import read_roster, topology_svg
from armhand.tools.pictures.viewer_shots import close_up, open_recording, save_screenshot, show_moment

CARRYING_STEP = "transfer"
# Where the close-up looks from and at (metres, world frame): from the table's far side, so
# the camera stand is not in the way, above the pick and place poses.
CLOSE_UP_EYE = (0.95, 0.85, 0.6)
CLOSE_UP_TARGET = (0.3, 0.05, 0.15)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m armhand.tools.pictures", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("docs/pictures"), help="directory (default %(default)s)")
    parser.add_argument("--roster", type=Path, default=Path("deploy/roster.toml"), help="default %(default)s")
    parser.add_argument("--keep-recording", type=Path, metavar="FILE.rrd", help="also keep the demo's recording")
    args = parser.parse_args(argv)
    missing = headless_viewer.missing_parts() + ([] if browser.chromium_binary() else ["chromium"])
    if missing:
        print(f"pictures: this machine lacks {', '.join(missing)} (Debian: apt-get install "
              f"{headless_viewer.DEBIAN_PACKAGES} chromium)", file=sys.stderr)  # fmt: skip
        return 3
    if not args.roster.is_file():
        print(f"pictures: no roster at {args.roster}: run from the workspace root or give --roster", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="armhand-pictures-") as scratch:
        work = Path(scratch)
        recording = args.keep_recording or work / "demo.rrd"
        print("running the demo on simulators, recorded ...", flush=True)
        final = asyncio.run(record_demo(recording))
        print(f"  {final['sequence']}: {final['elapsed_s']:.2f} s; shooting the viewer ...", flush=True)
        viewer_pictures(recording, step_middle_ns(final, CARRYING_STEP), args.out)
        diagram(topology_svg(read_roster(args.roster)), args.out / "lab-topology", work)
        diagram(step_times_svg(final), args.out / "step-times", work)
    for picture in sorted(args.out.glob("*.png")):
        print(f"  {picture} ({picture.stat().st_size // 1000} kB)")
    return 0


def viewer_pictures(recording: Path, at_ns: int, out: Path) -> None:
    port = browser_free_port()
    with headless_viewer.virtual_screen() as display, headless_viewer.native_viewer(display, port) as viewer:
        open_recording(viewer, recording)
        show_moment(viewer, at_ns)
        save_screenshot(viewer, out / "demo-viewer.png", longest=1600)
        close_up(viewer, port, eye=CLOSE_UP_EYE, look_at=CLOSE_UP_TARGET)
        wait_for_single_view(viewer)
        show_moment(viewer, at_ns)
        save_screenshot(viewer, out / "demo-cell.png", longest=1200)


def wait_for_single_view(viewer, timeout: float = 30.0) -> None:
    """Until the close-up layout (the 3D view alone) is the one shown."""
    import time

    deadline = time.monotonic() + timeout
    while len(viewer.get_state().views) != 1:
        if time.monotonic() > deadline:
            raise RuntimeError("the viewer did not take the close-up layout")
        time.sleep(0.2)


def diagram(svg: str, stem: Path, work: Path) -> None:
    width, height = map(int, re.search(r'width="(\d+)" height="(\d+)"', svg).groups())
    stem.with_suffix(".svg").write_text(svg)
    page = work / f"{stem.name}.html"
    write_page(svg, page)
    browser.render_page(page, stem.with_suffix(".png"), width, height)


def browser_free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


if __name__ == "__main__":
    sys.exit(main())
