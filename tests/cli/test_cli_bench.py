"""`armhand bench`: the parts it lists, and the load part's JSON document from a real run."""

from __future__ import annotations

import json
import subprocess
import sys

CLI = [sys.executable, "-m", "armhand.client.cli.main", "bench"]


def test_help_lists_every_part_with_the_load_options():
    result = subprocess.run([*CLI, "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for word in ("kin", "arm", "hand", "coord", "monitor", "load", "--duration", "--subscribers", "--commanders", "--json"):
        assert word in result.stdout


def test_an_unknown_part_is_refused():
    result = subprocess.run([*CLI, "teleport"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "unknown part teleport" in result.stderr


def test_a_short_load_run_reports_every_field_as_one_json_document():
    result = subprocess.run([*CLI, "load", "--duration", "3", "--json"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    document = json.loads(result.stdout)  # the whole stdout is the one document
    assert document["machine"]
    load = document["results"]["load on the simulated cell"]
    run = load["run"]
    assert run["subscribers"] == 10 and run["commanders"] == 5 and run["duration_s"] >= 3.0 and not run["crashed"]
    assert {s["key"] for s in load["states"]} >= {"arm/state", "hand/state"}
    for state in load["states"]:
        assert {"published", "published_per_s", "delivered_min", "missing_total", "gaps_total", "age_p99_ms_max"} <= state.keys()
    for event in load["events"]:
        assert {"published", "gaps_total", "missing_total", "out_of_order_total"} <= event.keys()
    assert len(load["subscribers"]) == 10
    assert {"state_received", "state_missing", "state_gaps", "event_gaps"} <= load["subscribers"][0].keys()
    ops = {row["op"] for row in load["latency"]}
    assert {"all", "all but queued moves", "kin fk", "hand move (now)"} <= ops
    assert all({"n", "ok", "refused", "p50_ms", "p99_ms", "max_ms"} <= row.keys() for row in load["latency"])
    assert load["replies"]["requests"] > 0 and load["replies"]["exactly_once"] == load["replies"]["requests"]
    processes = {row["process"] for row in load["memory"]}
    assert processes == {"router", "sim cr1", "sim ssc32", "arm", "hand", "kin", "coord"}
    assert all(row["start_kib"] > 0 and row["end_kib"] > 0 for row in load["memory"])
