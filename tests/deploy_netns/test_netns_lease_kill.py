"""Multi-host: an operator's program on C holds the motion lease and starts a long
arm move; SIGKILLed (nothing closed cleanly), its lease token goes and the arm server on B
stops the arm at once, says why, and frees the lease for the next operator."""

from __future__ import annotations

import json
import time

import pytest

from tests.deploy_netns.netns_cell import (
    ARM_EVENT,
    ARM_STATE,
    HAND_EVENT,
    events,
    farthest,
    next_state,
    operator_ok,
    states,
    wait_still,
)
from tests.deploy_netns.netns_lab import HERE, OPERATOR, PYTHON

pytestmark = pytest.mark.cell

STOP_BUDGET_S = 2.0  # the kill closes TCP, so the token goes at once; the rest is the serial line
SLOW_JOVRD = 3
FAR = ([-20.0, 40.0, 90.0, 0.0, 45.0, 0.0], [30.0, 20.0, 110.0, 20.0, 30.0, 30.0])


def test_sigkilled_lease_holder_stops_the_moving_arm(healthy_lab):
    lab = healthy_lab
    start = wait_still(lab)
    target = farthest(FAR, start["q"])
    since = lab.d_watch.mark()
    holder = lab.start(
        "lease holder",
        "c",
        [
            PYTHON,
            str(HERE / "netns_lease_holder.py"),
            str(lab.host_config(OPERATOR)),
            "op-c",
            str(SLOW_JOVRD),
            *map(str, target),
        ],
    )
    try:
        _, _, line = holder.wait_for(lambda text: text.startswith('{"moving"'), timeout=30)
        predicted = json.loads(line)["predicted_s"]
        assert predicted > 3, f"the move must outlast the test's budget; predicted {predicted} s"
        next_state(lab, ARM_STATE, timeout=10, predicate=lambda s: s["moving"])
        started_at = next(s["_t"] for s in states(lab, ARM_STATE, since) if s["moving"])
        time.sleep(0.5)  # well into the move
        holder.kill()
        killed_at = time.monotonic()
        stopped = next_state(lab, ARM_STATE, timeout=STOP_BUDGET_S + 3, predicate=lambda s: not s["moving"])
        took = stopped["_t"] - killed_at
        print(f"arm stopped {took:.2f} s after the lease holder's SIGKILL ({predicted:.1f} s move)")
        assert took <= STOP_BUDGET_S, f"stopped {took:.2f} s after the kill"
        assert stopped["_t"] < started_at + predicted - 1.0, "the move ran (nearly) to its end"
        assert max(abs(a - b) for a, b in zip(stopped["q"], target, strict=False)) > 5, (stopped["q"], target)

        def lost(key: str) -> list[dict]:
            return [e for e in events(lab, key, since) if e["kind"] == "lease" and e["level"] == "error"]

        deadline = time.monotonic() + 3
        while not (lost(ARM_EVENT) and lost(HAND_EVENT)) and time.monotonic() < deadline:
            time.sleep(0.05)
        for key in (ARM_EVENT, HAND_EVENT):
            messages = [e["message"] for e in lost(key)]
            # The holder is named with the identity the router authenticated: alice/op-c.
            assert messages and all(f"'{OPERATOR}/op-c'" in m and "vanished" in m for m in messages), (key, messages)
        # The lease is free: the next operator moves without anyone releasing anything.
        operator_ok(lab, "arm", "jovrd", "100")
        # Watched from before the command: a short move may be over before the command exits.
        before_move = lab.d_watch.mark()
        operator_ok(lab, "arm", "mvj", *map(str, start["q"]), "--mode", "wait")
        lab.d_watch.wait_for(lambda r: r.get("key") == ARM_STATE and r["msg"]["moving"], 10, since=before_move)
        wait_still(lab)
    finally:
        holder.stop()
        lab.armhand("c", OPERATOR, "arm", "jovrd", "100")
