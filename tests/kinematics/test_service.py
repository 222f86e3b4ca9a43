"""The kinematics service over real Zenoh on loopback: every kinematics query (arm fk, ik,
duration; hand fk, ik; system fk)."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from armhand.client.cell import Cell
from armhand.kinematics import RV2A, ArmHand, Talos, matrix_to_xyzabc
from armhand.kinservice.service import KinematicsService
from armhand.runtime import Node, Refused
from armhand.schemas import KeySpace
from tests.fixtures.zenoh_helpers import connect_config, listen_config

PREFIX = "armhand-test"
ARM = RV2A()
HAND = Talos()
Q = [10.0, 20.0, 100.0, 5.0, 40.0, 15.0]
TOOL = [0.0, 0.0, 120.0, 0.0, 0.0, 0.0]
pytestmark = pytest.mark.timeout(60)  # the old per-test wait_for deadline


@pytest.fixture
async def kin(zenoh_endpoint):
    """The kinematics service on one session and a client's `cell.kin` on another."""
    node = await Node.open(listen_config(zenoh_endpoint), KeySpace(PREFIX), "kin")
    KinematicsService().declare(node)
    cell = Cell(await Node.open(connect_config(zenoh_endpoint), KeySpace(PREFIX), "client"))
    await asyncio.sleep(0.3)  # let the sessions find each other
    try:
        yield cell.kin
    finally:
        cell.close()
        node.close()


async def test_arm_fk_single_and_batch_match_the_library(kin):
    reply = await kin.arm_fk(Q, tool=TOOL)
    T, flag = ARM.fk(Q, tool=TOOL)
    np.testing.assert_allclose(reply["T"], T, atol=1e-9)
    np.testing.assert_allclose(reply["pose"], matrix_to_xyzabc(T), atol=1e-9)
    assert reply["flag"] == flag
    batch = np.array([Q, [0, 30, 100, 0, 45, 0], [-20, 10, 120, 30, -50, 90]], dtype=float)
    reply = await kin.arm_fk(batch)
    T, flags = ARM.fk(batch)
    assert np.array(reply["T"]).shape == (3, 4, 4) and reply["flag"] == flags.tolist()
    np.testing.assert_allclose(reply["T"], T, atol=1e-9)


async def test_arm_ik_rows_by_flag_nan_rows_and_batches(kin):
    T, flag = ARM.fk(Q)
    reply = await kin.arm_ik(T.tolist())
    q = np.array(reply["q"], dtype=float)
    assert q.shape == (8, 6)
    np.testing.assert_allclose(q[flag], Q, atol=1e-6)
    assert np.isnan(q[:4]).all()  # BELOW is out of the joint limits
    poses = matrix_to_xyzabc(ARM.fk(np.array([Q, [0, 30, 100, 0, 45, 0]]))[0])
    reply = await kin.arm_ik(poses, base=[100.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert np.array(reply["q"], dtype=float).shape == (2, 8, 6)


async def test_arm_refusals(kin):
    with pytest.raises(Refused) as error:
        await kin.arm_fk([0, 0, 200, 0, 0, 0])
    assert error.value.code == "out_of_range" and "J3 = 200" in error.value.message and "50..170" in error.value.message
    with pytest.raises(Refused) as error:
        await kin.arm_ik([3000.0, 0.0, 400.0, 180.0, 0.0, 180.0])
    assert error.value.code == "unreachable"
    with pytest.raises(Refused) as error:
        await kin.arm_fk([0, 0, 90, 0, 0])
    assert error.value.code == "bad_request" and "q" in error.value.message
    with pytest.raises(Refused) as error:
        await kin.arm_ik([300.0, 0.0, math.nan, 0.0, 0.0, 0.0])
    assert error.value.code == "bad_request" and "target[2]" in error.value.message


async def test_arm_duration(kin):
    start = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0]
    T, _ = ARM.fk([20.0, 30.0, 100.0, 0.0, 45.0, 0.0])
    seconds = await kin.arm_duration(start, "mov", matrix_to_xyzabc(T), jovrd=50)
    # J1 travels 20 deg at 150 deg/s * 50 % with 0.2 s ramps: a trapezoid of 0.2 + 20/75 s
    assert seconds == pytest.approx(0.2 + 20 / 75, rel=1e-6)
    with pytest.raises(Refused) as error:
        await kin.arm_duration(start, "mov", [3000.0, 0, 400, 180, 0, 180])
    assert error.value.code == "unreachable"


async def test_hand_and_system_queries(kin):
    J = np.zeros((4, 5))
    J[1] = [30, 40, 50, 60, -20]
    J[2] = 20
    reply = await kin.hand_fk(J)
    np.testing.assert_allclose(reply["T"], HAND.fk(J), atol=1e-9)
    np.testing.assert_allclose(reply["gen"], HAND.gencoords(J), atol=1e-9)
    ik = await kin.hand_ik(gen=reply["gen"])
    below = np.array(ik["below"], dtype=float)
    assert below.shape == (4, 5)
    np.testing.assert_allclose(HAND.fk(np.where(np.isnan(below), 0, below)), HAND.fk(J), atol=1e-6)
    bad = J.copy()
    bad[1, 4] = 50
    with pytest.raises(Refused) as error:
        await kin.hand_fk(bad)
    assert error.value.code == "out_of_range" and "finger 5 q2 = 50" in error.value.message
    system = await kin.system_fk(Q, J)
    chain = ArmHand(ARM, HAND)
    np.testing.assert_allclose(system["palm"], chain.palm(Q), atol=1e-9)
    np.testing.assert_allclose(system["tips"], chain.tips(Q, J), atol=1e-9)


async def test_every_request_gets_exactly_one_reply_under_concurrency(kin):
    calls = [kin.arm_fk(Q) for _ in range(20)] + [kin.arm_fk([0, 0, 999, 0, 0, 0]) for _ in range(20)]
    results = await asyncio.gather(*calls, return_exceptions=True)
    assert sum(isinstance(r, dict) for r in results) == 20
    assert sum(isinstance(r, Refused) and r.code == "out_of_range" for r in results) == 20

