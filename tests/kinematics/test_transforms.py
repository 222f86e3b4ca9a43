"""MELFA pose vectors <-> 4x4 transforms, both ways, including gimbal lock (B = +-90)."""

import numpy as np
import pytest

from armhand.kinematics import as_transform, invert_transform, matrix_to_xyzabc, wrap_degrees, xyzabc_to_matrix
from tests.kinematics.kin_reference import melfa, pose_errors


def test_vector_to_matrix_is_trans_rz_ry_rx():
    v = [300.0, -100.0, 400.0, 30.0, -20.0, 135.0]
    assert np.allclose(xyzabc_to_matrix(v), melfa(*v), atol=1e-14)


def test_known_pose_from_the_manual_example():
    # (300, -100, 400, 180, 0, 180): tool pointing straight down.
    T = xyzabc_to_matrix([300, -100, 400, 180, 0, 180])
    assert np.allclose(T[:3, :3], np.diag([-1.0, 1.0, -1.0]), atol=1e-15)
    assert np.allclose(T[:3, 3], [300, -100, 400])


def test_round_trip_random_batch():
    rng = np.random.default_rng(1)
    v = np.column_stack([rng.uniform(-900, 900, (5000, 3)), rng.uniform(-180, 180, (5000, 3))])
    v[:, 4] = rng.uniform(-89.9, 89.9, 5000)
    back = matrix_to_xyzabc(xyzabc_to_matrix(v))
    assert back.shape == (5000, 6)
    assert np.allclose(back, v, atol=1e-9)


def test_matrix_round_trip_everywhere_including_near_gimbal_lock():
    rng = np.random.default_rng(2)
    v = np.column_stack([rng.uniform(-900, 900, (4000, 3)), rng.uniform(-180, 180, (4000, 3))])
    v[:1000, 4] = 90.0 - 10.0 ** rng.uniform(-12, -1, 1000)
    v[1000:2000, 4] = -90.0 + 10.0 ** rng.uniform(-12, -1, 1000)
    T = xyzabc_to_matrix(v)
    T2 = xyzabc_to_matrix(matrix_to_xyzabc(T))
    dp, dr = pose_errors(T, T2)
    assert dp.max() < 1e-9 and dr.max() < 1e-12


@pytest.mark.parametrize("b", [90.0, -90.0])
def test_gimbal_lock_reports_c_zero_and_the_same_rotation(b):
    rng = np.random.default_rng(3)
    for a, c in rng.uniform(-180, 180, (50, 2)):
        T = melfa(10, 20, 30, a, b, c)
        v = matrix_to_xyzabc(T)
        assert v[5] == 0.0
        assert abs(v[4] - b) < 1e-6
        # At B = +90 only A - C is defined; at B = -90 only A + C.
        expected_a = wrap_degrees(a - c if b > 0 else a + c)
        assert abs(wrap_degrees(v[3] - expected_a)) < 1e-9
        dp, dr = pose_errors(T, melfa(*v))
        assert dp < 1e-12 and dr < 1e-12


def test_exact_gimbal_lock_matrix():
    # B = 90 built by hand: x axis of the tool = -z of the world.
    T = np.array([[0.0, 0, 1, 1], [0, 1, 0, 2], [-1, 0, 0, 3], [0, 0, 0, 1]])
    assert np.allclose(matrix_to_xyzabc(T), [1, 2, 3, 0, 90, 0], atol=1e-12)


def test_shapes_and_batches_of_batches():
    v = np.zeros((2, 3, 6))
    assert xyzabc_to_matrix(v).shape == (2, 3, 4, 4)
    assert matrix_to_xyzabc(xyzabc_to_matrix(v)).shape == (2, 3, 6)


def test_as_transform_accepts_both_and_rejects_others():
    T = melfa(1, 2, 3, 10, 20, 30)
    assert np.allclose(as_transform([1, 2, 3, 10, 20, 30]), T)
    assert np.array_equal(as_transform(T), T)
    assert as_transform(np.stack([T, T])).shape == (2, 4, 4)
    with pytest.raises(ValueError):
        as_transform([1, 2, 3])
    with pytest.raises(ValueError):
        as_transform(np.ones((4, 4)))
    with pytest.raises(ValueError):
        as_transform([np.nan, 0, 0, 0, 0, 0])


def test_invert_transform():
    T = melfa(10, -20, 30, 40, 50, 60)
    assert np.allclose(invert_transform(T) @ T, np.eye(4), atol=1e-13)
    batch = np.stack([T, melfa(1, 2, 3, 4, 5, 6)])
    assert np.allclose(invert_transform(batch) @ batch, np.eye(4), atol=1e-13)


def test_wrap_degrees_range():
    x = np.array([-540.0, -181.0, -180.0, 0.0, 179.0, 180.0, 181.0, 359.0, 720.5])
    w = wrap_degrees(x)
    assert np.all((w >= -180) & (w <= 180))
    assert np.allclose(np.cos(np.deg2rad(w)), np.cos(np.deg2rad(x)))
