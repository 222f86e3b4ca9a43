"""The simulated camera's world with plain data: when the hand grasps the object, how it
travels with the palm, where it lands when the hand lets go."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.vision_sim import cell_grasps, palm_in_world
from armhand.coordinator.vision_sim_world import GRASP_REACH_MM, SimulatedObject, closure
from armhand.kinematics import matrix_to_xyzabc, xyzabc_to_matrix
from armhand.schemas.arm import ArmState

CELL = load_cell_config()
OPEN = np.array(CELL.shape("open"))
POWER = np.array(CELL.shape("power"))
AT = (350.0, 0.0, 30.0, 15.0)


def lying() -> SimulatedObject:
    return SimulatedObject(AT, cell_grasps(CELL))


def grasp_palm(obj: SimulatedObject, shape: str = "power", dx: float = 0.0) -> np.ndarray:
    """The palm where the pick puts it to grasp the object with `shape` (moved `dx` mm in x)."""
    palm = obj.pose(0.0) @ xyzabc_to_matrix(np.array(CELL.grasp_offset(shape)))
    palm[0, 3] += dx
    return palm


def between(a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
    return a + fraction * (b - a)


def lifted(palm: np.ndarray, dx: float, dy: float, dz: float) -> np.ndarray:
    moved = palm.copy()
    moved[:3, 3] += (dx, dy, dz)
    return moved


def test_closure_measures_the_fingers_flexion_towards_a_shape():
    assert closure(POWER, POWER) == pytest.approx(1.0)
    assert closure(OPEN, POWER) < 0.1  # the open shape's bent little finger counts a little
    assert closure(between(OPEN, POWER, 0.9), POWER) == pytest.approx(0.9, abs=0.06)
    assert closure(np.full((4, 5), np.nan), POWER) == 0.0  # unknown joints count as straight
    assert closure(POWER + 30.0, POWER) == pytest.approx(1.0)  # beyond the shape is the shape


def test_a_closed_hand_at_the_grasp_pose_with_the_arm_still_takes_the_object_along():
    obj = lying()
    palm = grasp_palm(obj)
    obj.update(1.0, palm, hand_q=POWER)
    assert obj.held_with == "power"
    moved = lifted(palm, -50.0, 150.0, 100.0)
    turned = xyzabc_to_matrix(np.array([0, 0, 0, 0, 0, 30.0]))  # about the vertical
    moved[:3, :3] = turned[:3, :3] @ palm[:3, :3]
    obj.update(2.0, moved, hand_q=POWER)
    # Where the palm goes, the object goes, at the offset it had when grasped.
    np.testing.assert_allclose(obj.pose(2.0), moved @ np.linalg.inv(palm) @ xyzabc_to_matrix([*AT[:3], 0, 0, AT[3]]),
                               atol=1e-9)
    assert obj.pose(2.0)[2, 3] == pytest.approx(130.0)


def test_no_grasp_with_the_hand_open_or_the_palm_off_the_object():
    obj = lying()
    obj.update(1.0, grasp_palm(obj), hand_q=between(OPEN, POWER, 0.6))  # not closed yet
    obj.update(1.0, grasp_palm(obj, dx=GRASP_REACH_MM + 3.0), hand_q=POWER)  # beside it
    obj.update(1.0, grasp_palm(obj), hand_q=None)  # no hand state
    obj.update(1.0, None, hand_q=POWER)  # no arm state
    assert obj.held_with is None
    np.testing.assert_allclose(matrix_to_xyzabc(obj.pose(1.0)), [*AT[:3], 0, 0, AT[3]], atol=1e-9)
    fixed = SimulatedObject(AT, [])  # `armhand sim vision --fixed`: no grasp shapes at all
    fixed.update(1.0, grasp_palm(fixed), hand_q=POWER)
    assert fixed.held_with is None


def test_a_grasp_taken_on_the_way_down_slides_to_the_table_and_never_pushes_into_it():
    obj = lying()
    end = grasp_palm(obj)
    obj.update(1.0, lifted(end, 0.0, 0.0, 4.0), hand_q=POWER)  # closed 4 mm above the grasp pose
    assert obj.held_with == "power"
    obj.update(1.1, end, hand_q=POWER)  # the palm goes on down to its end
    assert obj.pose(1.1)[2, 3] == pytest.approx(AT[2])
    # Lifted, the object hangs at the grasp offset from where the palm ended.
    up = lifted(end, 0.0, 0.0, 100.0)
    obj.update(1.5, up, hand_q=POWER)
    np.testing.assert_allclose(obj.pose(1.5), up @ np.linalg.inv(xyzabc_to_matrix(CELL.grasp_offset("power"))),
                               atol=1e-9)


def test_the_pinch_grasps_at_its_own_offset():
    obj = lying()
    obj.update(1.0, grasp_palm(obj, "pinch"), hand_q=np.array(CELL.shape("pinch")))
    assert obj.held_with == "pinch"


def test_opening_lets_go_and_the_object_lands_flat_on_the_table_below():
    obj = lying()
    palm = grasp_palm(obj)
    obj.update(1.0, palm, hand_q=POWER)
    # Carried 60 mm above the table, tilted 20 degrees with the palm.
    tilt = xyzabc_to_matrix(np.array([0.0, 0.0, 0.0, 20.0, 0.0, 0.0]))
    carried = lifted(palm, -40.0, 120.0, 60.0) @ tilt
    obj.update(2.0, carried, hand_q=between(OPEN, POWER, 0.6))
    assert obj.held_with == "power"  # half open still holds (no grasp-and-drop chatter)
    in_air = obj.pose(2.0)
    obj.update(3.0, carried, hand_q=OPEN)
    assert obj.held_with is None
    x, y, z, a, b, c = matrix_to_xyzabc(obj.pose(3.0))
    expected_c = matrix_to_xyzabc(in_air)[5]
    np.testing.assert_allclose([x, y], in_air[:2, 3], atol=1e-9)
    assert (z, a, b, c) == pytest.approx((AT[2], 0.0, 0.0, expected_c))
    # It stays there when the palm goes away.
    obj.update(4.0, lifted(carried, 0.0, 0.0, 100.0), hand_q=OPEN)
    assert obj.pose(4.0)[2, 3] == pytest.approx(AT[2])


def test_a_circling_object_stops_circling_once_taken():
    obj = SimulatedObject(AT, cell_grasps(CELL), moving_mm=40.0, period_s=4.0, t0=0.0)
    assert obj.pose(1.0)[:2, 3] == pytest.approx([350.0, 40.0])  # a quarter turn
    palm = obj.pose(1.0) @ xyzabc_to_matrix(np.array(CELL.grasp_offset("power")))
    obj.update(1.0, palm, hand_q=POWER)
    obj.update(1.5, palm, hand_q=OPEN)
    assert obj.pose(3.0)[:2, 3] == pytest.approx([350.0, 40.0])


def test_the_palm_is_the_tool_pose_brought_to_the_cells_grasping_tool():
    palm = xyzabc_to_matrix(np.array([320.0, 40.0, 150.0, -90.0, 0.0, 90.0]))
    tool = np.array(CELL.tool)
    flange = palm @ np.linalg.inv(xyzabc_to_matrix(tool))
    with_palm_tool = ArmState(connected=True, pose=matrix_to_xyzabc(palm).tolist(), tool=tool.tolist())
    with_no_tool = ArmState(connected=True, pose=matrix_to_xyzabc(flange).tolist())
    np.testing.assert_allclose(palm_in_world(with_palm_tool, CELL.tool), palm, atol=1e-9)
    np.testing.assert_allclose(palm_in_world(with_no_tool, CELL.tool), palm, atol=1e-9)
    assert palm_in_world(ArmState(connected=True), CELL.tool) is None  # no pose yet (NaN)
