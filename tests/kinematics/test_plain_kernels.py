"""While a service loads its compiled kernels in the background, its other threads run the
kernels' plain copies (the same source, uncompiled). Those must give what the compiled
kernels give, NaN where they give NaN, on the paths a service takes: FK and IK (single,
serial and parallel batches, MELFA vectors, the choice of a solution), the motion model
(trapezoid, lines, posture keeping, quaternions) and the envelope check."""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from armhand.kinematics import (
    default_rv2a,
    matrix_to_xyzabc,
    plan_mov,
    plan_mvs,
    track_joints,
)
from armhand.kinematics._kernels import kernels, warming, warming_here
from armhand.kinematics._plain_kernels import PLAIN_PACKAGE
from armhand.kinematics.envelope import Envelope
from armhand.kinematics.rotations import matrix_to_quaternion, quaternion_to_matrix, slerp

READY = np.array([0.0, 30.0, 100.0, 0.0, 45.0, 0.0])


@contextmanager
def another_thread_loading() -> Iterator[None]:
    """What a service's background loading looks like to its other threads."""
    release = threading.Event()
    loader = threading.Thread(target=release.wait, name="kernel-load", daemon=True)
    warming_here(True, loader)
    loader.start()
    try:
        yield
    finally:
        warming_here(False, loader)
        release.set()
        loader.join()


def both_ways(compute: Callable[[], object]) -> tuple[object, object]:
    compiled = compute()
    with another_thread_loading():
        assert warming()
        uncompiled = compute()
    return compiled, uncompiled


def assert_same(compiled, uncompiled) -> None:
    if isinstance(compiled, (tuple, list)):
        assert type(uncompiled) is type(compiled) and len(uncompiled) == len(compiled)
        for a, b in zip(compiled, uncompiled, strict=True):
            assert_same(a, b)
    elif compiled is None or isinstance(compiled, (int, str)):
        assert uncompiled == compiled
    else:
        a, b = np.asarray(compiled, dtype=float), np.asarray(uncompiled, dtype=float)
        assert a.shape == b.shape
        assert np.array_equal(np.isnan(a), np.isnan(b))
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9, equal_nan=True)


@pytest.fixture(scope="module")
def joint_vectors() -> np.ndarray:
    rng = np.random.default_rng(7)
    arm = default_rv2a()
    lower, upper = arm.description.lower, arm.description.upper
    return rng.uniform(lower, upper, size=(300, 6))


def test_the_plain_copies_are_what_other_threads_get_while_kernels_load() -> None:
    compiled = kernels("_arm_ik_kernels")
    with another_thread_loading():
        plain = kernels("_arm_ik_kernels")
    assert plain.__name__ == f"{PLAIN_PACKAGE}._arm_ik_kernels"
    assert not hasattr(plain.ik_one_into, "py_func")  # a function, not a numba dispatcher
    assert kernels("_arm_ik_kernels") is compiled
    # Its helpers are plain too: a plain kernel never calls into a compiled one.
    assert not hasattr(sys.modules[f"{PLAIN_PACKAGE}._kernel_common"]._wrap_deg, "py_func")


def test_forward_and_inverse_kinematics_agree(joint_vectors: np.ndarray) -> None:
    arm = default_rv2a()
    T, _ = arm.fk(joint_vectors)
    vectors = matrix_to_xyzabc(T)
    unreachable = T[:5].copy()
    unreachable[:, 0, 3] += 5000.0  # out of reach: every row NaN
    targets = np.concatenate([T, unreachable])
    assert_same(*both_ways(lambda: arm.fk(joint_vectors)))  # parallel (>= 256)
    assert_same(*both_ways(lambda: arm.fk(joint_vectors[:10])))  # serial
    assert_same(*both_ways(lambda: [arm.fk(q)[0] for q in joint_vectors[:20]]))  # single poses
    assert_same(*both_ways(lambda: arm.ik(targets)))
    assert_same(*both_ways(lambda: arm.ik(vectors[:10])))
    assert_same(*both_ways(lambda: [arm.ik(np.ascontiguousarray(M)) for M in targets[-25:]]))
    assert_same(*both_ways(lambda: [arm.ik(np.ascontiguousarray(v)) for v in vectors[:20]]))
    assert_same(*both_ways(lambda: arm.ik_best(targets[:40], READY)))
    assert_same(*both_ways(lambda: [arm.ik_best(T[flag], READY, flag) for flag in range(8)]))


def test_the_motion_model_agrees() -> None:
    arm = default_rv2a()
    T, _ = arm.fk(READY)
    T_end = T.copy()
    T_end[:3, 3] += [120.0, -80.0, -60.0]

    def motions():
        line = plan_mvs(T, T_end, robot=arm)
        times = np.linspace(0.0, line.duration, 40)
        joint = plan_mov(READY, READY + [40.0, -10.0, 15.0, 30.0, -20.0, 90.0], robot=arm)
        track = track_joints(line, times, READY, robot=arm)
        return (line.sample(times), joint.sample(np.linspace(0.0, joint.duration, 40)),
                np.asarray(track.q), np.asarray(track.t))

    assert_same(*both_ways(motions))
    keys = matrix_to_quaternion(np.stack([T, T_end]))
    assert_same(*both_ways(lambda: quaternion_to_matrix(slerp(keys[0], keys[1], np.linspace(0, 1, 9)))))


def test_the_envelope_check_agrees() -> None:
    envelope = Envelope.from_file()
    postures = np.stack([np.zeros((4, 5)), np.full((4, 5), 60.0)])
    into_table = np.linspace(READY, [0.0, 120.0, 60.0, 0.0, 0.0, 0.0], 30)
    clear = np.linspace(READY, [60.0, 20.0, 110.0, 10.0, 40.0, 30.0], 30)

    def checks():
        found = envelope.check_path(into_table, postures)
        return (None if found is None else (found.volume, found.body, found.pose_index, found.depth_mm),
                envelope.check_path(clear, postures))

    compiled, uncompiled = both_ways(checks)
    assert compiled[0] is not None and compiled[1] is None  # the check could tell them apart
    assert_same(compiled, uncompiled)
