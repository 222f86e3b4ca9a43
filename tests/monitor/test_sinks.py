"""Sink flags: viewer URLs, the web viewer bound to 127.0.0.1 by default, several sinks."""

from __future__ import annotations

import argparse
import socket

import pytest
import rerun as rr

from armhand.client.monitor.sinks import SinkError, add_sink_arguments, open_sinks, viewer_url
from tests.fixtures.zenoh_helpers import free_port


def sink_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_sink_arguments(parser)
    return parser.parse_args(list(argv))


def test_viewer_urls():
    assert viewer_url("192.168.1.20:9876") == "rerun+http://192.168.1.20:9876/proxy"
    assert viewer_url("viewer-pc") == "rerun+http://viewer-pc:9876/proxy"
    assert viewer_url("rerun+http://h:1/proxy") == "rerun+http://h:1/proxy"


def test_no_sink_and_no_display_says_what_to_do(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(SinkError, match="--save"):
        open_sinks(rr.RecordingStream("armhand-test"), sink_args())


def local_addresses() -> list[str]:
    """This machine's non-loopback IPv4 addresses (none in some sandboxes)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("10.255.255.255", 1))
            address = s.getsockname()[0]
    except OSError:
        return []
    return [] if address.startswith("127.") else [address]


def test_web_viewer_and_file_at_once_web_on_loopback_only(tmp_path):
    web, grpc = free_port(), free_port()
    rec = rr.RecordingStream("armhand-test")
    sinks = open_sinks(
        rec,
        sink_args("--serve-web", "--web-port", str(web), "--grpc-port", str(grpc), "--save", str(tmp_path / "x.rrd")),
    )
    try:
        assert any(d.startswith(f"web viewer at http://localhost:{web}?url=") for d in sinks.described)
        with socket.create_connection(("127.0.0.1", web), timeout=2):
            pass
        for address in local_addresses():  # bound to 127.0.0.1: not reachable from the network
            with pytest.raises(OSError):
                socket.create_connection((address, web), timeout=1).close()
        rec.log("hello", rr.TextLog("hi"))
        rec.flush()
    finally:
        rec.disconnect()
        sinks.close()
    assert (tmp_path / "x.rrd").stat().st_size > 0
    assert sinks.web_server.returncode is not None
