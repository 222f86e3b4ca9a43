"""py-opw-kinematics as an independent oracle (the RV-2A fits the OPW parameterisation
exactly)."""

import numpy as np
import pytest

from armhand.kinematics import RV2A, wrap_degrees
from tests.kinematics.kin_reference import LOWER, UPPER, melfa

opw = pytest.importorskip("py_opw_kinematics")
from py_opw_kinematics._internal import Robot as OpwCore  # noqa: E402 - only once importorskip found it


@pytest.fixture(scope="module")
def peer():
    model = opw.KinematicModel(
        a1=100, a2=-130, b=0, c1=350, c2=250, c3=250, c4=85, offsets=(0.0,) * 6, flip_axes=(False,) * 6
    )
    return OpwCore(model, True)


@pytest.fixture(scope="module")
def arm():
    return RV2A()


def test_fk_agrees(arm, peer):
    rng = np.random.default_rng(30)
    q = rng.uniform(LOWER, UPPER, (2000, 6))
    theirs = np.asarray(peer.batch_forward(q, None)).reshape(-1, 4, 4)
    assert np.abs(arm.fk(q)[0] - theirs).max() < 1e-9


def _random_poses(rng, n):
    poses = []
    for _ in range(n):
        p = rng.uniform([-700, -700, -200], [700, 700, 1000])
        poses.append(melfa(*p, *rng.uniform(-180, 180, 3)))
    return np.array(poses)


def test_ik_solution_sets_agree_on_random_poses(arm, peer):
    rng = np.random.default_rng(31)
    T = _random_poses(rng, 4000)
    ours = arm.ik(T)
    limits = [(float(lo), float(hi)) for lo, hi in zip(LOWER, UPPER, strict=True)]
    joints, margin, _, _, wrist = peer.reach(np.ascontiguousarray(T.reshape(-1, 16)), limits, None, 1)
    compared = 0
    for i in range(len(T)):
        theirs_ok = np.isfinite(margin[i]) & (margin[i] >= 0)
        # Skip poses where the two could legitimately differ: a branch within 1e-6 deg of a
        # limit (tolerance handling) or a near-singular wrist (J4/J6 split).
        near = np.isfinite(margin[i]) & (np.abs(margin[i]) < 1e-6)
        if near.any() or (np.isfinite(wrist[i]) & (wrist[i] < 1e-6)).any():
            continue
        mine = ours[i][~np.isnan(ours[i, :, 0])]
        theirs = joints[i][theirs_ok]
        assert len(mine) == len(theirs), (i, mine, theirs)
        for row in mine:
            assert np.min(np.abs(wrap_degrees(theirs - row)).max(axis=1)) < 1e-7
        compared += 1
    assert compared > 3900
    # The random box must exercise both reachable and unreachable poses.
    counts = (~np.isnan(ours[:, :, 0])).sum(axis=1)
    assert (counts == 0).any() and (counts >= 2).any()
