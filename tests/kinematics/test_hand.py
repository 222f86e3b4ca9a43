"""TALOS hand: fingertip FK against the DH chain, generalised coordinates, finger IK."""

import numpy as np
import pytest

from armhand.kinematics import Talos
from tests.kinematics.kin_reference import FINGER_LOWER, FINGER_UPPER, finger_tip, pose_errors


@pytest.fixture(scope="module")
def hand():
    return Talos()


def random_hands(rng, n):
    J = rng.uniform(FINGER_LOWER, FINGER_UPPER, (n, 4, 5))
    J[:, 0, :4] = 0.0
    return J


def test_fk_matches_dh_chain_for_every_finger(hand):
    rng = np.random.default_rng(40)
    J = random_hands(rng, 2000)
    tips = hand.fk(J)
    assert tips.shape == (2000, 5, 4, 4)
    for k in range(5):
        assert np.abs(tips[:, k] - finger_tip(k, J[:, :, k])).max() < 1e-11
    assert hand.fk(J[0]).shape == (5, 4, 4)
    assert np.allclose(hand.fk(J[0]), tips[0])


def test_straight_hand():
    hand = Talos()
    tips = hand.fk(np.zeros((4, 5)))
    # Fingers 1-4 point along the palm's x; the index tip is L1 + L2 + L3 beyond its base.
    assert np.allclose(tips[0, :3, 3], [45.8 + 46 + 35 + 25.7, 0.0, 34.4])
    assert np.allclose(tips[4, :3, 3], [-45.8, 46 + 44.6 + 30.0, 34.4])


def test_gencoords(hand):
    rng = np.random.default_rng(41)
    J = random_hands(rng, 100)
    gen = hand.gencoords(J)
    assert gen.shape == (100, 5, 5)
    tips = hand.fk(J)
    assert np.allclose(gen[:, 0:3, :], np.swapaxes(tips[:, :, :3, 3], 1, 2))
    assert np.allclose(gen[:, 3, :], J[:, 0, :])
    assert np.allclose(gen[:, 4, :], J[:, 1:, :].sum(axis=1))
    assert hand.gencoords(J[0]).shape == (5, 5)


@pytest.mark.parametrize("form", ["frames", "gen"])
def test_round_trip_every_finger(hand, form):
    rng = np.random.default_rng(42)
    J = random_hands(rng, 20000)
    target = hand.fk(J) if form == "frames" else hand.gencoords(J)
    below, above = hand.ik(target)
    assert below.shape == above.shape == (20000, 4, 5)
    # The configuration the target came from is always found, in the right matrix.
    own = np.where((J[:, 2:3, :] > 0) | (J[:, 2:3, :] == 0), below, above)
    assert not np.isnan(own).any()
    assert np.abs(own - J).max() < 1e-6
    # Every returned column reproduces the fingertip and respects the limits.
    for J_sol in (below, above):
        ok = ~np.isnan(J_sol[:, 0, :])
        tips = hand.fk(np.nan_to_num(J_sol))
        dp, dr = pose_errors(tips, hand.fk(J))
        assert dp[ok].max() < 1e-6 and dr[ok].max() < 1e-9
        inside = (J_sol >= FINGER_LOWER) & (J_sol <= FINGER_UPPER)
        assert np.all(inside.all(axis=1)[ok])
        assert np.array_equal(np.isnan(J_sol).any(axis=1), np.isnan(J_sol).all(axis=1))
    assert np.all(below[:, 2][~np.isnan(below[:, 2])] >= 0)
    assert np.all(above[:, 2][~np.isnan(above[:, 2])] < 0)


def test_straight_finger_is_reported_once_as_below(hand):
    J = np.zeros((4, 5))
    J[1, :] = 10.0  # q3 = 0 on every finger
    below, above = hand.ik(hand.fk(J))
    assert np.allclose(below, J, atol=1e-6)
    assert np.isnan(above).all()


def test_below_out_of_limits_leaves_only_above(hand):
    # A fingertip reached with q3 < 0 whose mirror (BELOW) needs q4 beyond its -20 limit.
    J = np.zeros((4, 5))
    J[1:, :] = np.array([[60.0], [-15.0], [-10.0]])
    J[:2, 4] = [20.0, 20.0]  # the thumb: abducted, and q2 within its -90..30
    below, above = hand.ik(hand.fk(J))
    assert np.allclose(above, J, atol=1e-6)
    assert np.isnan(below).all()


def test_unreachable_targets_give_nan_columns(hand):
    J = np.zeros((4, 5))
    J[1:, :] = 30.0
    tips = hand.fk(J)
    tips[0, 0, 3] += 500.0  # index tip far out of reach
    tips[1, 1, 3] += 5.0  # middle tip off its finger's plane (fingers 1-4 cannot abduct)
    below, above = hand.ik(tips)
    assert np.isnan(below[:, 0]).all() and np.isnan(above[:, 0]).all()
    assert np.isnan(below[:, 1]).all() and np.isnan(above[:, 1]).all()
    assert not np.isnan(below[:, 2:]).any()
    gen = hand.gencoords(J)
    gen[3, 2] = 15.0  # abduction asked of the ring finger
    below, above = hand.ik(gen)
    assert np.isnan(below[:, 2]).all() and not np.isnan(below[:, 3]).any()


def test_thumb_abduction_limits(hand):
    J = np.zeros((4, 5))
    J[1:, 4] = [-30.0, 40.0, 20.0]
    for q1, reachable in ((-60.0, True), (90.0, True), (45.0, True), (95.0, False), (-61.0, False)):
        J[0, 4] = q1
        below, _ = hand.ik(hand.fk(J))
        assert np.isnan(below[0, 4]) != reachable
        if reachable:
            assert np.isclose(below[0, 4], q1)


def test_bad_shapes(hand):
    with pytest.raises(ValueError):
        hand.fk(np.zeros((5, 4)))
    with pytest.raises(ValueError):
        hand.ik(np.zeros((4, 4)))


def test_within_limits(hand):
    J = np.zeros((4, 5))
    assert hand.within_limits(J)
    J[0, 0] = 5.0
    assert not hand.within_limits(J)
