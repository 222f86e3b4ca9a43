"""Multi-host: the router on A crashing and coming back (systemd's Restart=on-failure)
needs no service restart: B's servers and the watchers reconnect by themselves, and C moves
the arm again, with the very same service processes."""

from __future__ import annotations

import time

import pytest

from tests.deploy_netns.netns_cell import (
    ARM_ALIVE,
    ARM_STATE,
    HAND_ALIVE,
    HAND_STATE,
    farthest,
    next_state,
    operator,
    operator_ok,
    wait_still,
)
from tests.deploy_netns.netns_lab import wait_until

pytestmark = pytest.mark.cell

TARGETS = ([5.0, 30.0, 100.0, 0.0, 45.0, 0.0], [-5.0, 30.0, 100.0, 0.0, 45.0, 0.0])
RECOVERY_S = 20.0  # Zenoh clients retry their router with a back-off of up to a few seconds


def test_router_restart_needs_no_service_restart(healthy_lab):
    lab = healthy_lab
    pids = {name: p.pid for name, p in lab.services.items()}
    since = lab.c_watch.mark()
    lab.router.kill()
    lab.c_watch.wait_for(lambda r: r.get("key") == ARM_ALIVE and r["alive"] is False, 5, since=since)
    lab.start_router()
    restarted_at = time.monotonic()

    for key in (ARM_ALIVE, HAND_ALIVE):
        lab.c_watch.wait_for(lambda r, k=key: r.get("key") == k and r["alive"] is True, RECOVERY_S, since=since)
    wait_until(lambda: operator(lab, "arm", "get-state", "--timeout", "2").returncode == 0, RECOVERY_S, interval=0.2,
               what="the operator's get-state answered")
    start = wait_still(lab)
    operator_ok(lab, "arm", "mvj", *map(str, farthest(TARGETS, start["q"])))
    next_state(lab, ARM_STATE, timeout=10, predicate=lambda s: s["moving"])
    print(f"commanding again {time.monotonic() - restarted_at:.2f} s after the router restarted")
    next_state(lab, HAND_STATE, timeout=5)
    wait_still(lab)

    assert {name: p.pid for name, p in lab.services.items()} == pids
    assert all(p.alive() for p in lab.services.values()), lab.dump()
