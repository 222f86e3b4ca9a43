"""`armhand bench stop` (its device table) on a short run: every row is there and the parts
add up; the latencies themselves are the bench's to print, not a test's to time."""

from __future__ import annotations

import pytest

from armhand.tools.bench.stop import format_rows, run_stop_bench


@pytest.mark.timeout(240)
def test_stop_bench_rows_add_up():
    rows = run_stop_bench(arm_stops=2, hand_stops=3)
    by_name = {r["what"]: r for r in rows}
    for device in ("hand", "arm"):
        total = by_name[f"{device}: STOP request -> STOP bytes, moving + polling"]
        inside = by_name[f"{device}: of which request in the server -> STOP bytes"]
        assert total["n"] == inside["n"] >= 1  # every STOP met a moving device
        assert 0 < inside["p50_ms"] <= total["p50_ms"] and inside["max_ms"] <= total["max_ms"]
    assert by_name["hand: STOP request -> STOP bytes, moving + polling"]["goal_ms"] == 5.0
    arm_goal = by_name["arm: STOP request -> STOP bytes, moving + polling"]["goal_ms"]
    assert 100.0 < arm_goal < 200.0  # a JPOSF exchange at 9600 8E2, plus 5 ms
    assert "arm: STOP request -> STOP bytes" in format_rows(rows)
