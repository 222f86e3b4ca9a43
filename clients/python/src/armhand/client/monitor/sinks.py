"""Where the monitor's recording goes: a native viewer, a web viewer, a viewer on another
machine, a file — several at once (one Rerun recording with several sinks).

The web viewer runs as a `rerun --serve-web` process bound to 127.0.0.1 unless `--bind`
says otherwise (the SDK's own web server would bind every interface), and it hosts the
gRPC proxy the recording streams into. The monitor stops it when it ends."""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

import rerun as rr

DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090


def add_sink_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("where the recording goes (several at once are fine)")
    group.add_argument("--spawn", action="store_true",
                       help="start the native Rerun viewer on this machine (the default when a display exists)")
    group.add_argument("--serve-web", action="store_true", help="host the web viewer (and its gRPC proxy) for browsers")
    group.add_argument(
        "--bind",
        default="127.0.0.1",
        metavar="IP",
        help="address the web viewer listens on (default 127.0.0.1: this machine only; 0.0.0.0 for the lab)",
    )
    group.add_argument(
        "--web-port",
        type=int,
        default=DEFAULT_WEB_PORT,
        metavar="PORT",
        help=f"web viewer HTTP port (default {DEFAULT_WEB_PORT})",
    )
    group.add_argument(
        "--grpc-port",
        type=int,
        default=DEFAULT_GRPC_PORT,
        metavar="PORT",
        help=f"gRPC port of the spawned viewer or of the web viewer's proxy (default {DEFAULT_GRPC_PORT})",
    )
    group.add_argument("--viewer", action="append", default=[], metavar="URL",
                       help="stream to a running viewer, e.g. rerun+http://192.168.1.20:9876/proxy or "
                            "192.168.1.20:9876 "
                            "(what rerun calls --connect; armhand's --connect is the Zenoh endpoint)")  # fmt: skip
    group.add_argument("--save", type=Path, metavar="FILE.rrd", help="write the recording to this file")


def viewer_url(text: str) -> str:
    """`host:port` or a full `rerun+http://host:port/proxy` URL -> the full URL."""
    if "://" in text:
        return text
    host, _, port = text.rpartition(":")
    if not host:
        host, port = text, str(DEFAULT_GRPC_PORT)
    return f"rerun+http://{host}:{port}/proxy"


def has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass
class Sinks:
    """The sinks of one recording, and the processes started for them."""

    described: list[str] = field(default_factory=list)
    web_server: subprocess.Popen | None = None

    def close(self) -> None:
        if self.web_server is not None and self.web_server.poll() is None:
            self.web_server.terminate()
            try:
                self.web_server.wait(5)
            except subprocess.TimeoutExpired:
                self.web_server.kill()
                self.web_server.wait()


class SinkError(RuntimeError):
    pass


def open_sinks(rec: rr.RecordingStream, args: argparse.Namespace) -> Sinks:
    """Attach every sink the flags ask for (the native viewer when none is asked and a
    display exists); raise SinkError with the reason when that is impossible."""
    sinks = Sinks()
    chosen: list = []
    spawn = args.spawn or not (args.serve_web or args.viewer or args.save)
    if spawn and not args.spawn and not has_display():
        raise SinkError("no display here for the native viewer: use --save FILE.rrd, --serve-web, or --viewer URL")
    if spawn:
        rr.spawn(
            port=args.grpc_port,
            connect=False,
            hide_welcome_screen=True,
            executable_path=str(rerun_binary()),
            recording=rec,
        )
        chosen.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{args.grpc_port}/proxy"))
        sinks.described.append(f"native viewer (gRPC port {args.grpc_port})")
    if args.serve_web:
        if spawn and args.grpc_port == DEFAULT_GRPC_PORT:
            raise SinkError(
                "--spawn and --serve-web both want gRPC port 9876; drop one, or give --grpc-port for the web proxy"
            )
        sinks.web_server, url = _start_web_viewer(args.bind, args.web_port, args.grpc_port)
        connect_host = "127.0.0.1" if args.bind in ("0.0.0.0", "::") else args.bind
        chosen.append(rr.GrpcSink(f"rerun+http://{_host(connect_host)}:{args.grpc_port}/proxy"))
        sinks.described.append(f"web viewer at {url}")
    for text in args.viewer:
        url = viewer_url(text)
        chosen.append(rr.GrpcSink(url))
        sinks.described.append(f"viewer at {url}")
    if args.save:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        chosen.append(rr.FileSink(args.save))
        sinks.described.append(f"file {args.save}")
    rec.set_sinks(*chosen)
    return sinks


def rerun_binary() -> Path:
    """The viewer that came with rerun-sdk (the wheel's rerun_cli), wherever PATH points."""
    import rerun_cli

    return Path(rerun_cli.__file__).parent / "rerun"


def _host(ip: str) -> str:
    return f"[{ip}]" if ":" in ip else ip


def _start_web_viewer(bind: str, web_port: int, grpc_port: int) -> tuple[subprocess.Popen, str]:
    """Start `rerun --serve-web`; returns the process and the URL to open in a browser."""
    command = [
        str(rerun_binary()),
        "--serve-web",
        "--bind",
        bind,
        "--port",
        str(grpc_port),
        "--web-viewer-port",
        str(web_port),
    ]
    # Its log goes to a file, not a pipe: nobody reads a pipe while the monitor runs, and a
    # full pipe would block the viewer.
    log = tempfile.TemporaryFile()  # noqa: SIM115 - the viewer writes to it after this returns
    process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                               env={**os.environ, "RERUN_APP_ONLY": "true"})  # fmt: skip
    unspecified = bind in ("0.0.0.0", "::")
    probe_host = "127.0.0.1" if unspecified else bind
    # What a browser must use: this machine's name when every interface is bound.
    public_host = socket.gethostname() if unspecified else ("localhost" if bind == "127.0.0.1" else _host(bind))
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline:
        if process.poll() is not None:
            log.seek(0)
            lines = log.read().decode(errors="replace").strip().splitlines()
            raise SinkError(
                f"the web viewer did not start: {lines[-1] if lines else f'exit status {process.returncode}'}"
            )
        if _port_open(probe_host, grpc_port) and _port_open(probe_host, web_port):
            proxy = quote(f"rerun+http://{public_host}:{grpc_port}/proxy", safe="")
            return process, f"http://{public_host}:{web_port}?url={proxy}"
        time.sleep(0.1)
    process.kill()
    process.wait()
    raise SinkError(f"the web viewer did not open ports {web_port} and {grpc_port} within 15 s")


def _port_open(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.3):
            return True
    except OSError:
        return False
