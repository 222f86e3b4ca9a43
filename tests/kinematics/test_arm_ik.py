"""RV-2A inverse kinematics: round trips, accuracy contract, NaN patterns, ik_best."""

import numpy as np
import pytest

from armhand.kinematics import RV2A, matrix_to_xyzabc, wrap_degrees, xyzabc_to_matrix
from tests.kinematics.kin_reference import LOWER, UPPER, arm_fk, arm_flag, pose_errors

TOOL = [10.0, -20.0, 150.0, 30.0, -45.0, 60.0]
BASE = [200.0, -100.0, 50.0, 5.0, -10.0, 90.0]
TOOL_T, BASE_T = xyzabc_to_matrix(TOOL), xyzabc_to_matrix(BASE)


@pytest.fixture(scope="module")
def arm():
    return RV2A()


def hard_joint_sets(rng, n_uniform=12000):
    """>= 20,000 joint vectors within the limits, stressing the places where IK breaks."""
    sets = [rng.uniform(LOWER, UPPER, (n_uniform, 6))]
    # Near-singular wrist: q5 at and around 0, J4 anywhere including its limits.
    q = rng.uniform(LOWER, UPPER, (3000, 6))
    q[:, 4] = rng.choice([0.0, 1e-10, -1e-10, 1e-7, -1e-7, 1e-4, -1e-4, 1e-2, -1e-2, 0.5], 3000)
    q[::3, 3] = rng.choice([160.0, -160.0, 159.9999999, -159.9999999], len(q[::3]))
    sets.append(q)
    # J4 near +-20, where the flip partner reaches J4's +-160 limit.
    q = rng.uniform(LOWER, UPPER, (2000, 6))
    q[:, 3] = rng.choice([20.0, -20.0, 20 + 1e-10, -20 - 1e-10, 20 - 1e-10, 19.99, -19.99, 20.01, -20.01], 2000)
    sets.append(q)
    # Joints exactly on their limits (reach boundary of the workspace: q3 = 50 stretches the
    # arm furthest, q2 on its limits, J1 at +-160, q5 at +-120, q6 at +-200).
    q = rng.uniform(LOWER, UPPER, (3000, 6))
    on_limit = rng.random((3000, 6)) < 0.4
    q = np.where(on_limit, np.where(rng.random((3000, 6)) < 0.5, LOWER, UPPER), q)
    q[:500, 2] = 50.0
    sets.append(q)
    return np.vstack(sets)


def test_round_trip_20000_joint_sets_with_tool_and_base(arm):
    rng = np.random.default_rng(20)
    q = hard_joint_sets(rng)
    assert len(q) >= 20000
    T = arm_fk(q, TOOL_T, BASE_T)
    sols = arm.ik(T, tool=TOOL, base=BASE)
    assert sols.shape == (len(q), 8, 6)
    own = sols[np.arange(len(q)), arm_flag(q)]
    # The posture the pose came from always has its solution.
    missing = np.isnan(own[:, 0])
    assert not missing.any(), q[missing][:5]
    # Where the wrist is well conditioned, it is the same joint vector (mod 360).
    regular = np.abs(np.sin(np.deg2rad(q[:, 4]))) > 1e-3
    assert np.abs(wrap_degrees(own[regular] - q[regular])).max() < 1e-7
    # No false solutions: every returned row reproduces the pose and has its row's FL1.
    rows = ~np.isnan(sols[..., 0])
    flat = sols[rows]
    dp, dr = pose_errors(arm_fk(flat, TOOL_T, BASE_T), np.repeat(T[:, None], 8, axis=1)[rows])
    assert dp.max() <= 1e-6 and dr.max() <= 1e-9, (dp.max(), dr.max())
    assert np.array_equal(arm_flag(flat), np.nonzero(rows)[1])
    assert np.all((flat >= LOWER) & (flat <= UPPER)) and np.all(np.abs(flat) <= 180.0)
    # Rows are NaN as whole rows.
    assert np.array_equal(np.isnan(sols).any(-1), np.isnan(sols).all(-1))


def test_below_rows_are_nan_within_limits(arm):
    rng = np.random.default_rng(21)
    sols = arm.ik(arm.fk(rng.uniform(LOWER, UPPER, (5000, 6)))[0])
    below = [0, 1, 4, 5]
    assert np.isnan(sols[:, below]).all()


def test_only_one_wrist_solution_when_j4_within_20(arm):
    rng = np.random.default_rng(22)
    q = rng.uniform(LOWER, UPPER, (3000, 6))
    q[:, 4] = rng.uniform(5, 120, 3000)  # non-flip, well away from the singularity
    q[:, 3] = rng.uniform(-19.99, 19.99, 3000)
    sols = arm.ik(arm.fk(q)[0])
    flags = arm.flag(q)
    assert not np.isnan(sols[np.arange(3000), flags, 0]).any()
    assert np.isnan(sols[np.arange(3000), flags - 1, 0]).all()  # its flip partner
    # Just outside +-20 the partner exists.
    q[:, 3] = rng.choice([-20.01, 20.01, 30.0, -30.0], 3000)
    sols = arm.ik(arm.fk(q)[0])
    assert not np.isnan(sols[np.arange(3000), flags - 1, 0]).any()


def test_singular_wrist_exactly(arm):
    q = np.array([10.0, 20.0, 100.0, 150.0, 0.0, -30.0])
    T, flag = arm.fk(q)
    sols = arm.ik(T)
    assert flag == 6 and not np.isnan(sols[6, 0])
    # Rounding may leave |sin q5| ~ 1e-16, so a non-flip twin (q5 = +tiny) may appear too.
    for row in (6, 7):
        if not np.isnan(sols[row, 0]):
            assert (sols[row, 4] > 0) == (row == 7)
            dp, dr = pose_errors(arm_fk(sols[row]), T)
            assert dp < 1e-9 and dr < 1e-12
            assert abs(wrap_degrees(sols[row, 3] + sols[row, 5] - (q[3] + q[5]))) < 1e-9
    # At the singularity itself J4 is free: J4 = 0 is reported, not a split made of noise.
    home = np.array([[0.0, 0, 1, 435], [0, 1, 0, 0], [-1, 0, 0, 730], [0, 0, 0, 1]])
    sols = arm.ik(home)
    assert np.isnan(sols[[0, 1, 2, 3, 4, 5]]).all()
    assert np.allclose(sols[6], [0, 0, 90, 0, 0, 0], atol=1e-12)
    assert np.isnan(sols[7, 0]) or np.allclose(sols[7], [0, 0, 90, 0, 0, 0], atol=1e-12)


def test_unreachable_and_malformed_targets(arm):
    assert np.isnan(arm.ik([2000, 0, 0, 0, 0, 0])).all()
    bent = np.eye(4)
    bent[0, 1] = 0.1
    bent[:3, 3] = [400, 0, 500]
    assert np.isnan(arm.ik(bent)).all()
    with pytest.raises(ValueError):
        arm.ik(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        arm.ik(np.zeros((2, 5)))


def test_vector_and_matrix_targets_scalar_and_batch_agree(arm):
    rng = np.random.default_rng(23)
    T, _ = arm.fk(rng.uniform(LOWER, UPPER, (400, 6)), tool=TOOL)
    V = matrix_to_xyzabc(T)
    by_matrix = arm.ik(T, tool=TOOL)
    by_vector = arm.ik(V, tool=TOOL)
    assert np.allclose(by_matrix, by_vector, atol=1e-7, equal_nan=True)
    for i in range(0, 400, 37):
        assert np.allclose(arm.ik(T[i], tool=TOOL), by_matrix[i], atol=1e-12, equal_nan=True)
        assert np.allclose(arm.ik(V[i].tolist(), tool=TOOL), by_matrix[i], atol=1e-7, equal_nan=True)
    # A non-contiguous or read-only batch is accepted.
    ro = T.copy()
    ro.setflags(write=False)
    assert np.allclose(arm.ik(ro[::2], tool=TOOL), by_matrix[::2], equal_nan=True)


def test_ik_best_least_travel_and_flag(arm):
    q_now = np.array([5.0, 10.0, 100.0, 40.0, 30.0, 10.0])
    target, _ = arm.fk([10.0, 15.0, 95.0, 45.0, 35.0, 20.0])
    q, flag = arm.ik_best(target, q_now)
    assert flag == 7 and np.allclose(q, [10.0, 15.0, 95.0, 45.0, 35.0, 20.0], atol=1e-9)
    # The flip posture is further away but can be asked for.
    q_flip, flag_flip = arm.ik_best(target, q_now, flag=6)
    assert flag_flip == 6 and q_flip[4] < 0
    assert arm.ik_best(target, q_now, flag=5) is None  # BELOW
    assert arm.ik_best([3000, 0, 0, 0, 0, 0], q_now) is None
    with pytest.raises(ValueError):
        arm.ik_best(target, q_now, flag=9)


def test_ik_best_metric_is_largest_single_joint_move(arm):
    target, _ = arm.fk([0.0, 30.0, 100.0, 60.0, 40.0, 0.0])
    sols = arm.ik(target)
    q_now = np.array([0.0, 30.0, 100.0, 0.0, 0.0, 0.0])
    q, flag = arm.ik_best(target, q_now)
    valid = [r for r in range(8) if not np.isnan(sols[r, 0])]
    travel = {r: np.max(np.abs(sols[r] - q_now)) for r in valid}
    assert flag == min(travel, key=travel.get)
    assert np.max(np.abs(q - q_now)) == pytest.approx(min(travel.values()))


def test_ik_best_continues_j6_past_180(arm):
    q_true = np.array([0.0, 20.0, 100.0, 30.0, 40.0, 190.0])
    target, _ = arm.fk(q_true)
    q, flag = arm.ik_best(target, [0.0, 20.0, 100.0, 30.0, 40.0, 185.0])
    assert np.allclose(q, q_true, atol=1e-9) and flag == 7
    q, _ = arm.ik_best(target, [0.0, 20.0, 100.0, 30.0, 40.0, 0.0])
    assert np.isclose(q[5], -170.0)


def test_ik_best_batch(arm):
    rng = np.random.default_rng(24)
    q_true = rng.uniform(LOWER, UPPER, (50, 6))
    q_true[:, 5] = rng.uniform(-170, 170, 50)
    T, flags = arm.fk(q_true)
    T[0, 0, 3] = 5000.0  # unreachable
    q, rows = arm.ik_best(T, q_true)
    assert rows[0] == -1 and np.isnan(q[0]).all()
    assert np.array_equal(rows[1:], flags[1:])
    assert np.allclose(q[1:], q_true[1:], atol=1e-7)


@pytest.fixture(scope="module")
def unlimited_arm(tmp_path_factory):
    """The RV-2A with every joint free in [-180, 180], so the elbow can reach its singularities."""
    from importlib import resources

    text = resources.files("armhand.kinematics").joinpath("data", "rv2a.toml").read_text()
    text = text.replace(
        "lower = [-160.0, -45.0, 50.0, -160.0, -120.0, -200.0]",
        "lower = [-180.0, -180.0, -180.0, -180.0, -180.0, -180.0]",
    )
    text = text.replace(
        "upper = [160.0, 135.0, 170.0, 160.0, 120.0, 200.0]", "upper = [180.0, 180.0, 180.0, 180.0, 180.0, 180.0]"
    )
    path = tmp_path_factory.mktemp("wide") / "rv2a_wide.toml"
    path.write_text(text)
    return RV2A.from_file(path)


def test_elbow_stretched_and_folded_on_the_reach_boundary(unlimited_arm):
    """At full stretch / fold the elbow cosine is +-1 up to rounding: never lose the pose."""
    arm = unlimited_arm
    rng = np.random.default_rng(25)
    stretched = 90.0 - np.degrees(np.arctan2(250.0, 130.0))  # theta3 = -atan2(d4, a3)
    q = rng.uniform(-170, 170, (4000, 6))
    q[:2000, 2] = stretched + rng.choice([0.0, 1e-9, -1e-9, 1e-6], 2000)
    q[2000:, 2] = wrap_degrees(stretched + 180.0 + rng.choice([0.0, 1e-9, -1e-9, 1e-6], 2000))
    q[:, 4] = rng.uniform(5, 170, 4000)  # keep the wrist regular
    T, _ = arm.fk(q)
    sols = arm.ik(T)
    # The posture's RIGHT/LEFT and FLIP bits are well defined; ABOVE/BELOW is a rounding
    # coin toss at the boundary, so look for the solution in either elbow row.
    flags = arm_flag(q) & 0b101
    pair = sols[np.arange(4000)[:, None], np.stack([flags, flags | 2], axis=1)]
    assert (~np.isnan(pair[..., 0])).any(axis=1).all()
    rows = ~np.isnan(sols[..., 0])
    dp, dr = pose_errors(arm_fk(sols[rows]), np.repeat(T[:, None], 8, axis=1)[rows])
    assert dp.max() <= 1e-6 and dr.max() <= 1e-9
