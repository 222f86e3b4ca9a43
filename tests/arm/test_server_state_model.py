"""The arm server's state follows the joints and settings it knows, however often it is
built: the pose is computed again only when the joints or TOOL/BASE changed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armhand.arm.server.model import ArmModel
from armhand.kinematics import default_rv2a, matrix_to_xyzabc

READY_Q = (0.0, 30.0, 100.0, 0.0, 45.0, 0.0)


@pytest.fixture(scope="module")
def robot():
    return default_rv2a()


def fk_pose(robot, model: ArmModel, q) -> list[float]:
    T, _ = robot.fk(np.asarray(q, dtype=np.float64), tool=model.settings.tool_array, base=model.settings.base_array)
    return [float(v) for v in matrix_to_xyzabc(T)]


def state(model: ArmModel):
    return model.to_state(connected=True, moving=False)


def test_no_joints_yet_is_nan(robot):
    model = ArmModel.for_robot(robot)
    first = state(model)
    assert all(math.isnan(v) for v in first.q + first.pose) and first.flag is None


def test_the_pose_follows_new_joints_and_joints_changed_in_place(robot):
    model = ArmModel.for_robot(robot)
    model.q = np.array(READY_Q)
    at_ready = state(model)
    assert at_ready.q == list(READY_Q)
    assert at_ready.pose == pytest.approx(fk_pose(robot, model, READY_Q))
    assert state(model).pose == at_ready.pose  # unchanged joints, same pose

    moved = (20.0, 30.0, 100.0, 0.0, 45.0, 0.0)
    model.q = np.array(moved)  # a JPOSF answer: a new array
    assert state(model).q == list(moved)
    assert state(model).pose == pytest.approx(fk_pose(robot, model, moved))

    model.q[5] = 90.0  # written in place: still seen
    assert state(model).q[5] == 90.0
    assert state(model).pose == pytest.approx(fk_pose(robot, model, model.q))


def test_the_pose_follows_a_new_tool(robot):
    model = ArmModel.for_robot(robot)
    model.q = np.array(READY_Q)
    before = state(model).pose
    model.update_settings(tool=(0.0, 0.0, 100.0, 0.0, 0.0, 0.0))
    after = state(model).pose
    assert after == pytest.approx(fk_pose(robot, model, READY_Q))
    assert after != pytest.approx(before)


def test_each_state_owns_its_lists(robot):
    model = ArmModel.for_robot(robot)
    model.q = np.array(READY_Q)
    first = state(model)
    first.q[0] = 999.0
    first.pose[0] = 999.0
    second = state(model)
    assert second.q[0] == READY_Q[0] and second.pose[0] != 999.0
