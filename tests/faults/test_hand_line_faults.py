"""The hand server meeting every fault the SSC-32 simulator can raise (issue 9 item 1): each
is seen in the state within 1.5 s and says what happened, the move pending when it struck
gets exactly one reply, and the server recovers by itself once the fault clears."""

from __future__ import annotations

import asyncio

from fault_probe import DETECTION_BUDGET_S, StateWatch, ask_counting, faulty, healthy
from sibling_modules import sibling_module

hand_cell = sibling_module("hand", "hand_cell").hand_cell

# fault -> (value, words the state's fault must contain, codes the pending move may get)
LINE_FAULTS = {
    "mute": (None, "did not answer", {"timeout", "not_ready"}),
    "garbage": (None, "unreadable", {"device_error", "not_ready"}),
    "truncate": (None, "did not answer", {"timeout", "not_ready"}),
    # 115200 baud carries a 9-byte answer in 0.8 ms: only a device far slower than its
    # line stands out from scheduling noise (see armhand.runtime.line_health).
    "slow": (100.0, "answers slowly", {"ok"}),
    "drop": (None, "", {"not_ready", "timeout"}),
}


def test_every_line_fault_is_detected_answered_and_recovered(tmp_path, zenoh_endpoint):
    async def body():
        async with hand_cell(tmp_path, zenoh_endpoint) as cell:
            loop = asyncio.get_running_loop()
            watch = StateWatch(loop)
            cell.client.hand.subscribe(watch)
            await watch.first(loop.time(), healthy)
            node, key = cell.client.node, cell.client.node.keys.hand_cmd
            report = {}
            for i, (fault, (value, words, codes)) in enumerate(LINE_FAULTS.items()):
                injected = loop.time()
                await cell.sim.inject(fault, value)
                pulse = 1400 + 20 * i
                pending = asyncio.create_task(ask_counting(node, key, {"op": "move_pulses", "pw": {"7": pulse}, "ms": 0}))
                detected = await watch.first(injected, faulty)
                state = next(s for at, s in watch.states if at >= injected and faulty(s))
                replies = await pending
                assert replies.count == 1, f"{fault}: {replies.codes}"
                assert set(replies.codes) <= codes, f"{fault}: the pending move got {replies.refusals or replies.oks}"
                if fault == "drop":
                    assert state["connected"] is False, state
                else:
                    assert words in (state["fault"] or ""), f"{fault}: the state says {state['fault']!r}"
                cleared = loop.time()
                await cell.sim.clear(fault)
                recovered = await watch.first(cleared, healthy, timeout=15.0)
                await cell.client.hand.move_pulses({7: 1600}, ms=0)
                assert cell.sim.targets().get(7) == 1600, f"{fault}: the move after recovery did not arrive"
                report[fault] = (detected, recovered)
            late = {f: round(d, 2) for f, (d, _) in report.items() if d > DETECTION_BUDGET_S}
            assert not late, f"detected later than {DETECTION_BUDGET_S} s: {late} (all: {report})"
            print("hand faults (detected s, recovered s):", {f: (round(d, 2), round(r, 2)) for f, (d, r) in report.items()})

    asyncio.run(asyncio.wait_for(body(), 180))
