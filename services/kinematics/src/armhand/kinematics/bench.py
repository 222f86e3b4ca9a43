"""Throughput of the arm's FK and IK, with py-opw-kinematics measured as a peer when installed.

``run_kinematics_bench()`` returns one row per (implementation, operation, N); the
``armhand bench kin`` command prints them. N = 1 times the single-pose call (the scalar
path: one 6-vector or one 4x4 per call); larger N time one batched call.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from .arm import RV2A, default_rv2a

PEER_NAME = "py-opw-kinematics"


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
        "operation": operation,
        "N": n,
        "poses_per_s": n / seconds,
        "us_per_pose": seconds / n * 1e6,
    }


def _random_joints(arm: RV2A, n: int, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(arm.lower, arm.upper, size=(n, 6))


def _peer_robot(arm: RV2A):
    """py-opw-kinematics' Rust core with the same arm (devices.md 1.2), or None if not installed.

    The core (``_internal.Robot``) takes numpy 4x4 matrices; the package's Python wrapper
    adds scipy RigidTransform conversions that would be timed too.
    """
    try:
        from py_opw_kinematics import KinematicModel
        from py_opw_kinematics._internal import Robot
    except ImportError:
        return None
    d = arm.description
    model = KinematicModel(
        a1=float(d.dh_a[1]),
        a2=-float(d.dh_a[3]),
        b=0.0,
        c1=float(d.dh_d[0]),
        c2=float(d.dh_a[2]),
        c3=float(d.dh_d[3]),
        c4=float(d.flange[2, 3]),
        offsets=(0.0,) * 6,
        flip_axes=(False,) * 6,
    )
    return Robot(model, degrees=True)


def run_kinematics_bench(
    sizes: Iterable[int] = (1, 100, 10_000),
    min_time: float = 0.3,
    rounds: int = 5,
    include_peer: bool = True,
    seed: int = 0,
) -> list[dict]:
    """FK and IK (all eight postures) throughput at each N.

    Rows: ``implementation`` ("armhand" or the peer's name), ``peer`` (bool), ``operation``
    ("fk" / "ik"), ``N``, ``poses_per_s``, ``us_per_pose``. Targets are FK poses of random
    joint vectors within the limits (so most have two or more solutions).
    """
    arm = default_rv2a()
    rng = np.random.default_rng(seed)
    peer = _peer_robot(arm) if include_peer else None
    limits = [(float(lo), float(hi)) for lo, hi in zip(arm.lower, arm.upper)]
    rows: list[dict] = []
    for n in sizes:
        q = _random_joints(arm, n, rng)
        T, _ = arm.fk(q)
        if n == 1:
            q1, T1 = q[0].copy(), T[0].copy()
            rows.append(_row("armhand", "fk", 1, _best_seconds_per_call(lambda q1=q1: arm.fk(q1), min_time, rounds)))
            rows.append(_row("armhand", "ik", 1, _best_seconds_per_call(lambda T1=T1: arm.ik(T1), min_time, rounds)))
        else:
            rows.append(_row("armhand", "fk", n, _best_seconds_per_call(lambda q=q: arm.fk(q), min_time, rounds)))
            rows.append(_row("armhand", "ik", n, _best_seconds_per_call(lambda T=T: arm.ik(T), min_time, rounds)))
        if peer is None:
            continue
        if n == 1:
            joints = tuple(float(x) for x in q[0])
            pose = np.array(T[0])
            rows.append(_row(PEER_NAME, "fk", 1, _best_seconds_per_call(lambda joints=joints: peer.forward(joints, None), min_time, rounds)))
            rows.append(_row(PEER_NAME, "ik", 1, _best_seconds_per_call(lambda pose=pose: peer.inverse(pose, None, None), min_time, rounds)))
        else:
            flat = np.ascontiguousarray(T.reshape(n, 16))
            rows.append(_row(PEER_NAME, "fk", n, _best_seconds_per_call(lambda q=q: peer.batch_forward(q, None), min_time, rounds)))
            rows.append(
                _row(
                    PEER_NAME,
                    "ik",
                    n,
                    _best_seconds_per_call(lambda flat=flat: peer.reach(flat, limits, None, 0), min_time, rounds),
                )
            )
    return rows


def format_rows(rows: list[dict]) -> str:
    """A plain-text table of benchmark rows."""
    lines = [f"{'implementation':<20} {'op':<3} {'N':>7} {'poses/s':>14} {'us/pose':>10}"]
    for r in rows:
        lines.append(
            f"{r['implementation']:<20} {r['operation']:<3} {r['N']:>7} {r['poses_per_s']:>14,.0f} {r['us_per_pose']:>10.3f}"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_kinematics_bench()))
