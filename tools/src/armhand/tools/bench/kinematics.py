"""Throughput of the arm's FK and IK, with the peer libraries of peer_kinematics measured
in the same run when installed (extra `bench`).

``run_kinematics_bench()`` returns one row per (implementation, operation, N); the
``armhand bench kin`` command prints them. N = 1 times the single-pose call (the scalar
path: one 6-vector or one 4x4 per call); larger N time one batched call.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from armhand.kinematics.arm import RV2A, default_rv2a
from armhand.tools.peer_kinematics import Peer, check_against, load_peers


def _best_seconds_per_call(call: Callable[[], object], min_time: float, rounds: int) -> float:
    """Best over ``rounds`` of the mean call time in a loop lasting at least ``min_time`` s."""
    call()  # warm: compile / cache load, first-touch allocations
    loops = 1
    while True:  # find a loop count that lasts long enough to time
        start = time.perf_counter()
        for _ in range(loops):
            call()
        elapsed = time.perf_counter() - start
        if elapsed >= min_time / rounds or loops >= 1 << 24:
            break
        loops *= 2
    best = elapsed / loops
    for _ in range(rounds - 1):
        start = time.perf_counter()
        for _ in range(loops):
            call()
        best = min(best, (time.perf_counter() - start) / loops)
    return best


def _row(implementation: str, operation: str, n: int, seconds: float) -> dict:
    return {
        "implementation": implementation,
        "peer": implementation != "armhand",
        "measured": True,
        "operation": operation,
        "N": n,
        "poses_per_s": n / seconds,
        "us_per_pose": seconds / n * 1e6,
    }


def _random_joints(arm: RV2A, n: int, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(arm.lower, arm.upper, size=(n, 6))


def _note_row(name: str, note: str, operation: str = "-", n: int = 0) -> dict:
    return {"implementation": name, "peer": True, "measured": False, "operation": operation, "N": n, "note": note}


def _peer_rows(
    peer: Peer, n: int, q: np.ndarray, T: np.ndarray, ours: dict, min_time: float, rounds: int
) -> list[dict]:
    """The peer on the same joints and targets as ours at this N, with ours / theirs."""
    one = n == 1
    q_native = peer.native_q(q[0] if one else q)
    T_native = peer.native_T(T[0] if one else T)
    fk = peer.fk_one if one else peer.fk_batch
    ik = peer.ik_one if one else peer.ik_batch
    rows = [_row(peer.name, "fk", n, _best_seconds_per_call(lambda: fk(q_native), min_time, rounds))]
    if peer.ik_batch_max is not None and n > peer.ik_batch_max:
        rows.append(
            _note_row(peer.name, f"not timed at this N: one pose per call (see N <= {peer.ik_batch_max})", "ik", n)
        )
    else:
        rows.append(_row(peer.name, "ik", n, _best_seconds_per_call(lambda: ik(T_native), min_time, rounds)))
    for row in rows:
        if row["measured"]:
            row["x_armhand"] = ours[(row["operation"], n)] / row["poses_per_s"]
            row["ik_kind"] = peer.ik_label if row["operation"] == "ik" else ""
    return rows


def run_kinematics_bench(
    sizes: Iterable[int] = (1, 100, 10_000),
    min_time: float = 0.3,
    rounds: int = 5,
    include_peer: bool = True,
    seed: int = 0,
) -> list[dict]:
    """FK and IK (all eight postures) throughput at each N, and each installed peer's on the
    same joints and targets.

    Rows: ``implementation`` ("armhand" or the peer's name), ``peer`` (bool), ``measured``,
    ``operation`` ("fk" / "ik"), ``N``, ``poses_per_s``, ``us_per_pose``; a peer's rows add
    ``x_armhand`` (our poses/s over theirs) and ``check`` (its FK and IK against ours). A
    peer not installed, or not modelling the same arm, gets one row with a ``note`` and no
    timings. Targets are FK poses of random joint vectors within the limits (so most have
    two or more solutions).
    """
    arm = default_rv2a()
    rng = np.random.default_rng(seed)
    peers, missing = load_peers(arm) if include_peer else ([], {})
    rows: list[dict] = [_note_row(name, why) for name, why in missing.items()]
    timed_peers = []
    for peer in peers:
        check = check_against(peer, arm, np.random.default_rng(seed + 1))
        if check.agrees:
            timed_peers.append((peer, check))
        else:
            rows.append(_note_row(peer.name, "not timed: " + check.describe()))
    ours: dict[tuple[str, int], float] = {}
    for n in sizes:
        q = _random_joints(arm, n, rng)
        T, _ = arm.fk(q)
        if n == 1:
            q1, T1 = q[0].copy(), T[0].copy()
            timed = (("fk", lambda q1=q1: arm.fk(q1)), ("ik", lambda T1=T1: arm.ik(T1)))
        else:
            timed = (("fk", lambda q=q: arm.fk(q)), ("ik", lambda T=T: arm.ik(T)))
        for operation, call in timed:
            row = _row("armhand", operation, n, _best_seconds_per_call(call, min_time, rounds))
            ours[(operation, n)] = row["poses_per_s"]
            rows.append(row)
        for peer, check in timed_peers:
            for row in _peer_rows(peer, n, q, T, ours, min_time, rounds):
                row["check"] = check.describe()
                rows.append(row)
    return rows


def format_rows(rows: list[dict]) -> str:
    """A plain-text table of benchmark rows, then each peer's check against ours."""
    lines = [f"{'implementation':<28} {'op':<22} {'N':>7} {'poses/s':>14} {'us/pose':>10} {'armhand x':>10}"]
    checks: dict[str, str] = {}
    for r in rows:
        if not r["measured"]:
            if r["operation"] == "-":
                checks[r["implementation"]] = r["note"]
            else:
                lines.append(f"{r['implementation']:<28} {r['operation']:<22} {r['N']:>7}  {r['note']}")
            continue
        op = r.get("ik_kind") or ("ik (8 postures)" if r["operation"] == "ik" else r["operation"])
        ratio = f"{r['x_armhand']:>10.2f}" if "x_armhand" in r else " " * 10
        lines.append(
            f"{r['implementation']:<28} {op:<22} {r['N']:>7} {r['poses_per_s']:>14,.0f} "
            f"{r['us_per_pose']:>10.3f} {ratio}"
        )
        if r["peer"] and "check" in r:
            checks[r["implementation"]] = r["check"]
    if checks:
        lines.append("armhand x = armhand poses/s / the peer's (> 1: armhand is faster)")
        lines += [f"  {name}: {text}" for name, text in checks.items()]
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_kinematics_bench()))
