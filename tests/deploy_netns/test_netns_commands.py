"""Multi-host: the operator on C moves the arm on B through the router on A, and the
logger on D receives every state message the arm and hand servers publish."""

from __future__ import annotations

import json
import math
import time

import pytest

from tests.deploy_netns.netns_cell import ARM_STATE, HAND_STATE, farthest, next_state, operator_ok, states, wait_still

pytestmark = pytest.mark.cell

TARGETS = ([10.0, 30.0, 100.0, 0.0, 45.0, 0.0], [-10.0, 25.0, 95.0, 5.0, 40.0, 10.0])


def test_operator_on_c_moves_the_arm_on_b_through_the_router(healthy_lab):
    lab = healthy_lab
    start = wait_still(lab)
    target = farthest(TARGETS, start["q"])
    reply = json.loads(operator_ok(lab, "arm", "mvj", *map(str, target), "--json"))
    assert reply["ok"] and reply["predicted_s"] > 0, reply
    next_state(lab, ARM_STATE, timeout=10, predicate=lambda s: s["moving"])
    end = wait_still(lab, timeout=reply["predicted_s"] + 15)
    assert all(math.isclose(a, b, abs_tol=0.05) for a, b in zip(end["q"], target, strict=False)), (end["q"], target)


def test_logger_on_d_receives_every_state_message(healthy_lab):
    lab = healthy_lab
    window = 3.0
    target = farthest(TARGETS, wait_still(lab)["q"])
    since = lab.d_watch.mark()
    # A move during the window: the arm server's state rate changes while the arm moves.
    operator_ok(lab, "arm", "mvj", *map(str, target))
    time.sleep(window)
    for key, least_hz in ((ARM_STATE, 3.0), (HAND_STATE, 20.0)):
        received = states(lab, key, since)
        runs = {s["run"] for s in received}
        assert len(runs) == 1, f"{key}: a service restarted during the window: {runs}"
        seqs = [s["seq"] for s in received]
        missing = sorted(set(range(seqs[0], seqs[-1] + 1)) - set(seqs))
        assert not missing, f"{key}: {len(missing)} of {seqs[-1] - seqs[0] + 1} messages lost, e.g. seq {missing[:10]}"
        assert seqs == sorted(set(seqs)), f"{key}: duplicated or out of order"
        span = received[-1]["_t"] - received[0]["_t"]
        rate = (len(seqs) - 1) / span
        assert rate >= least_hz, f"{key}: {rate:.1f} messages/s over {span:.1f} s"
        print(f"{key}: {len(seqs)} messages, {rate:.1f}/s, no gap")
    wait_still(lab)
