"""Multi-host: B's cable pulled (its switch port down: no FIN, no RST) is detected
by C within 1.5 s, through the 1 s lease every deploy/ config announces; plugged back in,
B's services return on their own (same processes)."""

from __future__ import annotations

import time

import pytest

from tests.deploy_netns.netns_cell import ARM_ALIVE, ARM_STATE, HAND_ALIVE, HAND_STATE, next_state

pytestmark = pytest.mark.cell

BUDGET_S = 1.5
HOLD_S = 1.5


def test_b_link_down_is_detected_by_c_within_budget_and_b_comes_back(healthy_lab):
    lab = healthy_lab
    pids = {name: p.pid for name, p in lab.services.items()}
    since = lab.c_watch.mark()
    pulled_at = time.monotonic()
    lab.topology.cable("b", plugged=False)
    try:
        gone = {key: lab.c_watch.wait_for(lambda r, k=key: r.get("key") == k and r["alive"] is False, 5, since=since)
                for key in (ARM_ALIVE, HAND_ALIVE)}
        # Unplugged a while longer: B's own side times out too, so coming back is a real
        # reconnection by B's sessions, not a link that never noticed.
        time.sleep(HOLD_S)
    finally:
        plugged_at = time.monotonic()
        lab.topology.cable("b", plugged=True)
    detection = {key: record["t"] - pulled_at for key, record in gone.items()}
    print("link down detected by C after " + ", ".join(f"{k}: {v:.3f} s" for k, v in detection.items()))
    assert all(0 < d <= BUDGET_S for d in detection.values()), f"detection {detection} (budget {BUDGET_S} s)"

    back = {key: lab.c_watch.wait_for(lambda r, k=key: r.get("key") == k and r["alive"] is True, 20, since=since)
            for key in (ARM_ALIVE, HAND_ALIVE)}
    print("back at C after replug: " + ", ".join(f"{k}: {r['t'] - plugged_at:.2f} s" for k, r in back.items()))
    next_state(lab, ARM_STATE, timeout=10)
    next_state(lab, HAND_STATE, timeout=10)
    assert {name: p.pid for name, p in lab.services.items()} == pids
    assert all(p.alive() for p in lab.services.values()), lab.dump()
