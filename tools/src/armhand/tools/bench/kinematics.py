"""Throughput of the arm's FK and IK, with the peer libraries of peer_kinematics measured
in the same run when installed (extra `bench`); and the cell envelope's check of a move.

``run_kinematics_bench()`` returns one row per (implementation, operation, N); the
``armhand bench kin`` command prints them. N = 1 times the single-pose call (the scalar
path: one 6-vector or one 4x4 per call); larger N time one batched call. At each N, ours
and every peer's calls are timed in turns, round after round (best round each), so that a
shared machine's load changes weigh on both sides of a ratio alike.

``run_envelope_bench()`` times the arm server's envelope check of a move before any byte
goes out (envelope_guard.EnvelopeCheck.path on the joints the server follows the path
through), with two hand postures: p50 / p99 over many calls, goal 2 ms for a typical MVS.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from armhand.kinematics.arm import RV2A, default_rv2a
from armhand.tools.peer_kinematics import Peer, check_against, load_peers


def _loops_for(call: Callable[[], object], seconds: float) -> int:
    """A loop count of ``call`` lasting at least ``seconds`` (after one warming call:
    compile / cache load, first-touch allocations)."""
    call()
    loops = 1
    while loops < 1 << 24:
        start = time.perf_counter()
        for _ in range(loops):
            call()
        if time.perf_counter() - start >= seconds:
            break
        loops *= 2
    return loops


def _best_seconds_per_call(
    calls: dict[tuple[str, str], Callable[[], object]], min_time: float, rounds: int
) -> dict[tuple[str, str], float]:
    """Each call's best over ``rounds`` of the mean time in a loop lasting at least
    ``min_time / rounds`` s; every round times every call once, in turn."""
    loops = {name: _loops_for(call, min_time / rounds) for name, call in calls.items()}
    best = dict.fromkeys(calls, float("inf"))
    for _ in range(rounds):
        for name, call in calls.items():
            start = time.perf_counter()
            for _ in range(loops[name]):
                call()
            best[name] = min(best[name], (time.perf_counter() - start) / loops[name])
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


def _peer_calls(
    peer: Peer, n: int, q: np.ndarray, T: np.ndarray
) -> tuple[dict[tuple[str, str], Callable[[], object]], list[dict]]:
    """The peer's calls to time on the same joints and targets as ours at this N (keyed
    (peer, operation)), and a note row for what it cannot do at this N."""
    one = n == 1
    q_native = peer.native_q(q[0] if one else q)
    T_native = peer.native_T(T[0] if one else T)
    fk = peer.fk_one if one else peer.fk_batch
    ik = peer.ik_one if one else peer.ik_batch
    calls = {(peer.name, "fk"): lambda: fk(q_native)}
    notes = []
    if peer.ik_batch_max is not None and n > peer.ik_batch_max:
        notes.append(
            _note_row(peer.name, f"not timed at this N: one pose per call (see N <= {peer.ik_batch_max})", "ik", n)
        )
    else:
        calls[(peer.name, "ik")] = lambda: ik(T_native)
    return calls, notes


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
    arm.load_kernels()  # else the first single-pose FKs run uncompiled while the kernels load
    rng = np.random.default_rng(seed)
    peers, missing = load_peers(arm) if include_peer else ([], {})
    rows: list[dict] = [_note_row(name, why) for name, why in missing.items()]
    timed_peers = []
    peers_by_name = {peer.name: peer for peer in peers}
    for peer in peers:
        check = check_against(peer, arm, np.random.default_rng(seed + 1))
        if check.agrees:
            timed_peers.append((peer, check))
        else:
            rows.append(_note_row(peer.name, "not timed: " + check.describe()))
    route = arm.single_pose_route()
    checks = {peer.name: check.describe() for peer, check in timed_peers}
    for n in sizes:
        q = _random_joints(arm, n, rng)
        T, _ = arm.fk(q)
        if n == 1:
            q1, T1 = q[0].copy(), T[0].copy()
            calls = {("armhand", "fk"): lambda q1=q1: arm.fk(q1), ("armhand", "ik"): lambda T1=T1: arm.ik(T1)}
        else:
            calls = {("armhand", "fk"): lambda q=q: arm.fk(q), ("armhand", "ik"): lambda T=T: arm.ik(T)}
        notes = []
        for peer, _check in timed_peers:
            peer_calls, peer_notes = _peer_calls(peer, n, q, T)
            calls.update(peer_calls)
            notes += peer_notes
        seconds = _best_seconds_per_call(calls, min_time, rounds)
        for (implementation, operation), took in seconds.items():
            row = _row(implementation, operation, n, took)
            if implementation == "armhand":
                if n == 1:
                    row["route"] = route
            else:
                row["x_armhand"] = n / seconds[("armhand", operation)] / row["poses_per_s"]
                row["ik_kind"] = peers_by_name[implementation].ik_label if operation == "ik" else ""
                row["check"] = checks[implementation]
            rows.append(row)
        rows += notes
    return rows


def format_rows(rows: list[dict]) -> str:
    """A plain-text table of benchmark rows, then each peer's check against ours."""
    lines = [f"{'implementation':<28} {'op':<22} {'N':>7} {'poses/s':>14} {'us/pose':>10} {'armhand x':>10}"]
    checks: dict[str, str] = {}
    route = None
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
        if "route" in r:
            route = r["route"]
    if route:
        lines.append(f"armhand N = 1: {route}")
    if checks:
        lines.append("armhand x = armhand poses/s / the peer's (> 1: armhand is faster)")
        lines += [f"  {name}: {text}" for name, text in checks.items()]
    return "\n".join(lines)


# -- the envelope check -----------------------------------------------------------------

ENVELOPE_GOAL_MS = 2.0
_READY = np.array([0.0, 30.0, 100.0, 0.0, 45.0, 0.0])
# The cell's open hand (thumb aside) and power grasp (coordinator cell.toml shapes).
_OPEN = np.array([[0, 0, 0, 0, 70], [0, 0, 0, 35, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]], dtype=float)
_POWER = np.array([[0, 0, 0, 0, 70], [60, 60, 60, 60, 10], [60, 60, 60, 60, 40], [40, 40, 40, 40, 30]], dtype=float)


def _envelope_moves(arm: RV2A) -> list[tuple[str, np.ndarray]]:
    """(what, joints the server checks) for the timed moves: MVS followed on the server's
    grid (validation's path_times and track_joints), MOV/MVJ as their two ends."""
    from armhand.arm.server.validation import MAX_GRID_POINTS
    from armhand.kinematics import plan_mvs, track_joints
    from armhand.kinematics.motion import path_times

    T0, _ = arm.fk(_READY)
    moves = []
    # From READY the open fingertips are about 150 mm below the flange: 120 mm down brings
    # them within 30 mm of the table, where the fine pass runs too.
    for what, dx, dz in (("MVS 100 mm, well clear", -100.0, 0.0), ("MVS 120 mm down, near the table", 0.0, -120.0)):
        T1 = T0.copy()
        T1[0, 3] += dx
        T1[2, 3] += dz
        motion = plan_mvs(T0, T1, robot=arm)
        times = path_times(float(motion.duration), MAX_GRID_POINTS)
        moves.append((what, track_joints(motion, times, _READY, robot=arm).q))
    moves.append(("MVJ J1 0 -> 150 deg", np.array([_READY, [150.0, 30, 100, 0, 45, 0]])))
    moves.append(("MOV to the same pose (a target alone)", np.array([_READY, _READY])))
    return moves


def run_envelope_bench(calls: int = 2000) -> list[dict]:
    """The envelope check of each move with the hand open and in the power grasp (the
    server's current and commanded postures): one row per move, p50 / p99 of single calls."""
    from armhand.arm.server.envelope_guard import EnvelopeCheck
    from armhand.kinematics.envelope import Envelope

    arm = default_rv2a()
    envelope = Envelope.from_file()
    envelope.warm()
    hand = envelope.hand(np.stack([_OPEN, _POWER]))
    check = EnvelopeCheck(envelope, hand, ("open", "power"), np.eye(4))
    rows = []
    for what, q in _envelope_moves(arm):
        check.path(q, "bench")  # warm, and refuses if the bench's moves are not clear
        times = np.empty(calls)
        for i in range(calls):
            start = time.perf_counter()
            check.path(q, "bench")
            times[i] = time.perf_counter() - start
        p50, p99 = np.percentile(times, [50, 99]) * 1e3
        rows.append({"operation": "envelope check", "move": what, "path_points": len(q), "postures": 2,
                     "calls": calls, "p50_ms": float(p50), "p99_ms": float(p99), "goal_ms": ENVELOPE_GOAL_MS})
    return rows


def format_envelope_rows(rows: list[dict]) -> str:
    lines = [f"{'envelope check, 2 hand postures':<44} {'points':>7} {'p50 ms':>8} {'p99 ms':>8}  goal"]
    for r in rows:
        lines.append(f"{r['move']:<44} {r['path_points']:>7} {r['p50_ms']:>8.3f} {r['p99_ms']:>8.3f}  "
                     f"<= {r['goal_ms']:g} ms (a typical MVS)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_kinematics_bench()))
    print(format_envelope_rows(run_envelope_bench()))
