"""The load test's report: the subscribers' tallies and the commanders' answers gathered
into one document (JSON-ready), and its tables for the terminal."""

from __future__ import annotations

from collections import Counter, defaultdict

import numpy as np

from armhand.tools.load.commanders import QUEUED_OPS, Timed


def _latency_row(op: str, timed: list[Timed]) -> dict:
    outcomes = Counter(t.answer.outcome for t in timed)
    ms = np.array([t.answer.seconds for t in timed]) * 1e3
    return {
        "op": op, "n": len(timed), "ok": outcomes.pop("ok", 0), "refused": dict(sorted(outcomes.items())),
        "p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max()),
    }  # fmt: skip


def _latency(timed: list[Timed]) -> list[dict]:
    by_op: dict[str, list[Timed]] = defaultdict(list)
    for t in timed:
        by_op[t.op].append(t)
    rows = [_latency_row(op, items) for op, items in sorted(by_op.items())]
    immediate = [t for t in timed if t.op not in QUEUED_OPS]
    if immediate:
        rows.append(_latency_row("all but queued moves", immediate))
    if timed:
        rows.append(_latency_row("all", timed))
    return rows


def _replies(timed: list[Timed]) -> dict:
    counts = Counter(t.answer.replies for t in timed)
    return {"requests": len(timed), "exactly_once": counts.get(1, 0), "none": counts.get(0, 0),
            "more_than_once": sum(n for replies, n in counts.items() if replies > 1)}  # fmt: skip


def _streams(subscriber_reports: list[dict], prefix: str) -> tuple[list[dict], list[dict], list[dict]]:
    """Per state key and per event key across subscribers, and per subscriber."""
    keys = sorted({k for r in subscriber_reports for k in r["keys"]})
    states, events = [], []
    for key in keys:
        tallies = [r["keys"].get(key) for r in subscriber_reports]
        seen = [t for t in tallies if t is not None]
        published = max(t["published"] for t in seen)
        span = max(t["span_s"] for t in seen)
        row = {
            "key": key.removeprefix(prefix + "/"), "published": published,
            "published_per_s": (published - 1) / span if span > 0 else None,
            "subscribers_seeing": len(seen), "received_min": min(t["received"] for t in seen),
            "delivered_min": min(t["received"] / t["published"] for t in seen),
            "missing_total": sum(t["missing"] for t in seen), "gaps_total": sum(t["gaps"] for t in seen),
            "out_of_order_total": sum(t["out_of_order"] for t in seen),
            "restarts_max": max(t["restarts"] for t in seen),
            "age_p99_ms_max": max(t["age_p99_ms"] for t in seen), "age_max_ms": max(t["age_max_ms"] for t in seen),
        }  # fmt: skip
        (events if key.endswith("/event") else states).append(row)
    per_subscriber = []
    for i, report in enumerate(subscriber_reports):
        tallies = report["keys"].values()
        per_subscriber.append({
            "subscriber": i,
            "state_received": sum(t["received"] for k, t in report["keys"].items() if k.endswith("/state")),
            "state_missing": sum(t["missing"] for k, t in report["keys"].items() if k.endswith("/state")),
            "state_gaps": sum(t["gaps"] for k, t in report["keys"].items() if k.endswith("/state")),
            "event_received": sum(t["received"] for k, t in report["keys"].items() if k.endswith("/event")),
            "event_gaps": sum(t["gaps"] for k, t in report["keys"].items() if k.endswith("/event")),
            "out_of_order": sum(t["out_of_order"] for t in tallies), "undecodable": report["undecodable"],
        })  # fmt: skip
    return states, events, per_subscriber


def build_report(
    *,
    prefix: str,
    duration_s: float,
    bring_up_s: float,
    cell_up_s: float,
    torn_down_s: float,
    commanders: int,
    subscriber_reports: list[dict],
    timed: list[Timed],
    memory: list[dict],
    crashed: list[str],
) -> dict:
    states, events, per_subscriber = _streams(subscriber_reports, prefix)
    return {
        "run": {"duration_s": duration_s, "bring_up_s": bring_up_s, "cell_up_s": cell_up_s, "torn_down_s": torn_down_s,
                "subscribers": len(subscriber_reports),
                "commanders": commanders, "requests_per_s": len(timed) / duration_s if duration_s else None,
                "crashed": crashed},
        "states": states, "events": events, "subscribers": per_subscriber,
        "latency": _latency(timed), "replies": _replies(timed), "memory": memory,
    }  # fmt: skip


def _mib(kib: float | None) -> str:
    return f"{kib / 1024:8.1f}" if kib is not None else "       -"


def format_rows(report: dict) -> str:
    run = report["run"]
    out = [f"{run['duration_s']:.1f} s of load after {run['bring_up_s']:.1f} s of bring-up (the cell's processes up in "
           f"{run['cell_up_s']:.1f} s): {run['subscribers']} subscriber "
           f"processes, {run['commanders']} commanding clients, {run['requests_per_s']:.1f} requests/s"
           + (f"; CRASHED: {', '.join(run['crashed'])}" if run["crashed"] else "")]
    out += ["", (f"{'state key':<12} {'published':>9} {'per s':>7} {'delivered min':>13} {'missing':>7} {'gaps':>5} "
                 f"{'age p99 ms':>10} {'age max ms':>10}")]
    for r in report["states"]:
        rate = f"{r['published_per_s']:7.1f}" if r["published_per_s"] is not None else "      -"
        out.append(
            f"{r['key']:<12} {r['published']:>9} {rate} {100 * r['delivered_min']:12.2f}% {r['missing_total']:>7} "
            f"{r['gaps_total']:>5} {r['age_p99_ms_max']:>10.1f} {r['age_max_ms']:>10.1f}"
        )
    out += [
        "",
        f"{'event key':<12} {'published':>9} {'seq gaps (all subscribers)':>27} {'missing':>7} {'out of order':>12}",
    ]
    for r in report["events"]:
        out.append(
            f"{r['key']:<12} {r['published']:>9} {r['gaps_total']:>27} {r['missing_total']:>7} "
            f"{r['out_of_order_total']:>12}"
        )
    out += ["", f"{'subscriber':>10} {'states':>8} {'dropped':>7} {'gaps':>5} {'events':>7} {'event gaps':>10}"]
    for r in report["subscribers"]:
        out.append(f"{r['subscriber']:>10} {r['state_received']:>8} {r['state_missing']:>7} {r['state_gaps']:>5} "
                   f"{r['event_received']:>7} {r['event_gaps']:>10}")
    replies = report["replies"]
    out += ["", (f"requests {replies['requests']}: answered exactly once {replies['exactly_once']}, not answered "
                 f"{replies['none']}, more than once {replies['more_than_once']}")]
    out.append(f"{'op':<22} {'n':>6} {'ok':>6} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}  refused")
    for r in report["latency"]:
        refused = ", ".join(f"{code} {n}" for code, n in r["refused"].items()) or "-"
        out.append(
            f"{r['op']:<22} {r['n']:>6} {r['ok']:>6} {r['p50_ms']:>8.2f} {r['p99_ms']:>8.2f} {r['max_ms']:>8.2f}  "
            f"{refused}"
        )
    out += [
        "",
        f"{'process':<10} {'pid':>7} {'RSS MiB start':>13} {'middle':>8} {'end':>8} {'2nd half KiB':>12} {'%':>6}",
    ]
    for r in report["memory"]:
        growth = r["growth_second_half_kib"]
        pct = r["growth_second_half_pct"]
        out.append(
            f"{r['process']:<10} {r['pid']:>7} {_mib(r['start_kib']):>13} {_mib(r['middle_kib'])} {_mib(r['end_kib'])} "
            f"{growth if growth is not None else '-':>12} {pct if pct is None else f'{pct:6.2f}':>6}"
        )
    return "\n".join(out)
