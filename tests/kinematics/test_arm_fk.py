"""RV-2A forward kinematics and FL1 against the link-by-link DH chain."""

import numpy as np
import pytest

from armhand.kinematics import RV2A, xyzabc_to_matrix
from tests.kinematics.kin_reference import LOWER, UPPER, arm_fk, arm_flag, melfa

TOOL = [10.0, -20.0, 150.0, 30.0, -45.0, 60.0]
BASE = [200.0, -100.0, 50.0, 5.0, -10.0, 90.0]


@pytest.fixture(scope="module")
def arm():
    return RV2A()


def test_home_pose(arm):
    T, flag = arm.fk([0, 0, 90, 0, 0, 0])
    # Forearm horizontal: wrist at (100 + 250, 0, 350 + 250 + 130), flange 85 further along x.
    assert np.allclose(T[:3, 3], [435.0, 0.0, 730.0], atol=1e-12)
    assert np.allclose(T[:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    assert flag == 6  # RAF: right, above, q5 = 0 is flip


def test_fk_matches_dh_chain_with_tool_and_base(arm):
    rng = np.random.default_rng(10)
    q = rng.uniform(LOWER, UPPER, (3000, 6))
    T, flags = arm.fk(q, tool=TOOL, base=BASE)
    ref = arm_fk(q, xyzabc_to_matrix(TOOL), xyzabc_to_matrix(BASE))
    assert np.abs(T - ref).max() < 1e-10
    assert flags.shape == (3000,) and flags.dtype == np.int64


def test_scalar_and_batch_agree_and_accept_matrix_frames(arm):
    rng = np.random.default_rng(11)
    q = rng.uniform(LOWER, UPPER, (5, 6))
    T, flags = arm.fk(q, tool=melfa(*TOOL), base=melfa(*BASE))
    for i in range(5):
        Ti, fi = arm.fk(q[i], tool=TOOL, base=BASE)
        assert np.allclose(Ti, T[i], atol=1e-12) and fi == flags[i] and isinstance(fi, int)
    # Short and long batches take different kernels (serial / parallel).
    long_q = np.tile(q, (100, 1))
    T_long, f_long = arm.fk(long_q, tool=TOOL, base=BASE)
    assert np.allclose(T_long[:5], T, atol=1e-12) and np.array_equal(f_long[:5], flags)


def test_flag_against_wrist_centre_in_frames_1_and_2(arm):
    rng = np.random.default_rng(12)
    # Beyond the limits too, so that LEFT and BELOW occur.
    q = rng.uniform(-180, 180, (20000, 6))
    q[:2000, 4] = 0.0
    q[2000:4000, 4] = rng.choice([-1e-9, 1e-9], 2000)
    assert np.array_equal(arm.flag(q), arm_flag(q))
    assert set(np.unique(arm.flag(q))) == set(range(8))


def test_below_is_unreachable_within_limits(arm):
    rng = np.random.default_rng(13)
    flags = arm.flag(rng.uniform(LOWER, UPPER, (20000, 6)))
    assert np.all(flags & 2)


def test_fk_rejects_bad_shapes(arm):
    with pytest.raises(ValueError):
        arm.fk([1, 2, 3])
    with pytest.raises(ValueError):
        arm.fk(np.zeros((2, 2, 6)))


def test_within_limits(arm):
    assert arm.within_limits([0, 0, 90, 0, 0, 0])
    assert not arm.within_limits([0, 0, 40, 0, 0, 0])
    assert arm.within_limits(np.array([[0, 0, 90, 0, 0, 0], [0, 0, 40, 0, 0, 0]])).tolist() == [True, False]
