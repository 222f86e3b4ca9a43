"""Load: 10 subscriber processes and 5 commanding clients for 60 s on the simulated
cell (every service its own process), through `armhand bench load --json` so the command's
JSON document is checked in the same run. ARMHAND_LOAD_S changes the length."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from armhand.tools.load.run import format_rows

pytestmark = pytest.mark.cell

LOAD_S = float(os.environ.get("ARMHAND_LOAD_S", "60"))
SUBSCRIBERS, COMMANDERS = 10, 5
# Thresholds: see the comments at each assertion.
STATE_DELIVERED_MIN = 0.99
RSS_GROWTH_MAX_KIB = 2048
CLI = [sys.executable, "-m", "armhand.client.cli.main", "bench", "load"]


def test_the_cell_under_ten_subscribers_and_five_commanders(capsys):
    result = subprocess.run([*CLI, "--duration", f"{LOAD_S:g}", "--subscribers", str(SUBSCRIBERS),
                             "--commanders", str(COMMANDERS), "--json"],
                            capture_output=True, text=True, timeout=LOAD_S + 240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    document = json.loads(result.stdout)  # the whole stdout is the one document
    assert document["machine"]
    report = document["results"]["load on the simulated cell"]
    with capsys.disabled():  # the measured table (rates, drops, p99 latency, RSS) in every run's output
        print("\n" + format_rows(report))
    check_fields(report)
    run = report["run"]
    assert not run["crashed"], run["crashed"]
    assert run["subscribers"] == SUBSCRIBERS and run["duration_s"] >= LOAD_S

    # Events are published with congestion control BLOCK: every subscriber sees every one.
    assert {e["key"] for e in report["events"]} >= {"arm/event", "hand/event"}  # the mix moves both devices
    for event in report["events"]:
        assert event["subscribers_seeing"] == SUBSCRIBERS, event
        assert event["gaps_total"] == 0 and event["missing_total"] == 0 and event["out_of_order_total"] == 0, event
        assert event["restarts_max"] == 0, event

    # Every request is answered exactly once (a refusal is an answer); most of the mix succeeds.
    replies = report["replies"]
    assert replies["requests"] > 20 * LOAD_S  # the clients really were busy (about 35/s here)
    assert replies["exactly_once"] == replies["requests"], replies
    everything = next(r for r in report["latency"] if r["op"] == "all")
    assert everything["ok"] >= 0.95 * everything["n"], report["latency"]

    # States use congestion control DROP, so a loss is allowed by design; measured here: none
    # on loopback at these rates (hand about 60/s, arm about 10/s, to 10 subscribers), so
    # 99 % leaves room for a loaded machine without hiding a real delivery problem.
    for state in report["states"]:
        assert state["subscribers_seeing"] == SUBSCRIBERS, state
        assert state["delivered_min"] >= STATE_DELIVERED_MIN, state
        assert state["restarts_max"] == 0, state
    assert {s["key"] for s in report["states"]} >= {"arm/state", "hand/state"}

    # Memory flat. Measured here over the second half of 60 s runs: at most 110 KiB for any
    # process (allocator noise). In those 30 s the kinematics service answers about 580
    # requests, the hand server about 290 and publishes about 1900 states, so a leak of
    # 4 KiB per request or 1 KiB per state would pass 2 MiB; the bound is ~20x the noise.
    # (Runs much shorter than 60 s put start-up growth into the "second half": the router
    # grew 1.7 MiB in a 15 s run.)
    for process in report["memory"]:
        growth = process["growth_second_half_kib"]
        assert growth is not None and growth < RSS_GROWTH_MAX_KIB, process


def check_fields(load: dict) -> None:
    """The document has what `armhand bench load --json` promises its readers."""
    for state in load["states"]:
        assert {"published", "published_per_s", "delivered_min", "missing_total", "gaps_total",
                "age_p99_ms_max"} <= state.keys()
    for event in load["events"]:
        assert {"published", "gaps_total", "missing_total", "out_of_order_total"} <= event.keys()
    assert len(load["subscribers"]) == SUBSCRIBERS
    assert {"state_received", "state_missing", "state_gaps", "event_gaps"} <= load["subscribers"][0].keys()
    assert {"all", "all but queued moves", "kin fk", "hand move (now)"} <= {row["op"] for row in load["latency"]}
    assert all({"n", "ok", "refused", "p50_ms", "p99_ms", "max_ms"} <= row.keys() for row in load["latency"])
    assert {row["process"] for row in load["memory"]} == {"router", "sim cr1", "sim ssc32",
                                                          "arm", "hand", "kin", "coord"}
    assert all(row["start_kib"] > 0 and row["end_kib"] > 0 for row in load["memory"])
