"""The 1 s lease of deploy/hosts/*/routed.json5: a host that freezes (SIGSTOP: no FIN, no
keep-alives, like a pulled cable) loses its liveliness token at the others within 1.5 s."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import zenoh

from tests.deploy.deploy_helpers import DEPLOY, client_config, localized

# The frozen host: arm-pc's own config (lease 1000), holding the arm's liveliness token.
HOST = """
import sys, time, zenoh
config = zenoh.Config.from_file(sys.argv[1])
with zenoh.open(config) as session:
    token = session.liveliness().declare_token("armhand/alive/arm")
    print("up", flush=True)
    time.sleep(60)
"""


def test_frozen_host_is_dropped_within_1_5_s(router_process, zenoh_endpoint, tmp_path):
    router_process(DEPLOY / "router.json5", zenoh_endpoint)
    host_file = localized(DEPLOY / "hosts" / "arm-pc" / "routed.json5", tmp_path / "arm-pc.json5",
                          {"tcp/router.lab:7447": zenoh_endpoint})
    host = subprocess.Popen([sys.executable, "-c", HOST, str(host_file)], stdout=subprocess.PIPE, text=True)
    watcher = zenoh.open(client_config(zenoh_endpoint))
    alive, gone = threading.Event(), threading.Event()

    def on_token(sample: zenoh.Sample) -> None:
        (alive if sample.kind == zenoh.SampleKind.PUT else gone).set()

    subscriber = watcher.liveliness().declare_subscriber("armhand/alive/arm", on_token, history=True)
    try:
        assert host.stdout.readline().strip() == "up"
        assert alive.wait(5)
        os.kill(host.pid, signal.SIGSTOP)
        frozen_at = time.monotonic()
        assert gone.wait(3), "the frozen host's token never went"
        elapsed = time.monotonic() - frozen_at
        print(f"frozen host dropped after {elapsed:.2f} s")  # shown with -s
        assert elapsed < 1.5
    finally:
        subscriber.undeclare()
        watcher.close()
        os.kill(host.pid, signal.SIGKILL)  # SIGKILL works on a stopped process
        host.wait()
