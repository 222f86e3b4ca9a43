"""Sequences and their whole-sequence checks, without devices (pure planning)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.planning import ArmStart, Planner
from armhand.coordinator.sequences import SequenceBuilder, SequenceError, load_sequence, pick_and_place
from armhand.coordinator.vision import VisionTracker
from armhand.hand.calibration_file import default_calibration
from armhand.kinematics import ArmHand, as_transform, invert_transform, matrix_to_xyzabc, xyzabc_to_matrix
from armhand.runtime import Refused
from armhand.schemas import encode
from armhand.schemas.vision import VisionObject, VisionObjects

CELL = load_cell_config()
CAL = default_calibration()
LO, HI = CAL.usable_lo, CAL.usable_hi
START = ArmStart(q=np.array([0.0, 0.0, 90.0, 0.0, 0.0, 0.0]))


def seen(tracker: VisionTracker, world_xyz=(350.0, 0.0, 30.0), age_s: float = 0.05, label: str = "cube") -> np.ndarray:
    world = xyzabc_to_matrix(np.array([*world_xyz, 0.0, 0.0, 0.0]))
    in_camera = invert_transform(CELL.camera("cam0")) @ world
    message = VisionObjects(camera="cam0", image_t=time.time() - age_s,
                            objects=[VisionObject(id="7", label=label, pose=matrix_to_xyzabc(in_camera).tolist())])
    tracker.on_objects("armhand/vision/cam0/objects", encode(message))
    return world


def test_vision_target_is_mapped_to_the_world_through_the_extrinsics():
    tracker = VisionTracker(CELL)
    world = seen(tracker, (340.0, 25.0, 30.0))
    found = tracker.find("cube")
    np.testing.assert_allclose(found.world, world, atol=1e-9)


def test_stale_and_missing_detections_are_refused():
    tracker = VisionTracker(CELL)
    seen(tracker, age_s=CELL.max_age_s + 0.5)
    with pytest.raises(Refused) as error:
        tracker.find("cube")
    assert error.value.code == "not_ready" and "old" in error.value.message
    seen(tracker)
    with pytest.raises(Refused) as error:
        tracker.find("sphere")
    assert "sphere" in error.value.message


def test_pick_and_place_plans_every_step_and_synchronises_the_grasp():
    tracker = VisionTracker(CELL)
    world = seen(tracker)
    sequence = pick_and_place(CELL, "cube")
    steps = Planner(CELL, tracker).plan(sequence, START, LO, HI)
    names = [s.name for s in steps]
    assert names == ["home the hand", "tool = palm", "approach", "grasp", "lift", "transfer", "place", "release",
                     "retreat", "check the place"]
    check = steps[-1]
    assert check.arm is None and check.hand is None and check.seconds == 0.0
    assert check.check == {"label": "cube", "camera": None, "at": list(CELL.place), "within_mm": 10.0}
    assert steps[0].hand == {"op": "home"} and steps[0].arm is None
    grasp = steps[names.index("grasp")]
    assert grasp.sync and grasp.arm["op"] == "mvs" and grasp.hand["op"] == "move"
    assert grasp.arm_seconds > 0 and grasp.hand_ms == round(grasp.arm_seconds * 1000)
    # The grasp target is the palm at the shape's grasp offset from the object, in the world.
    palm = world @ xyzabc_to_matrix(np.array(CELL.grasp_offset("power")))
    np.testing.assert_allclose(as_transform(np.array(grasp.arm["target"])), palm, atol=1e-6)
    assert ArmHand().arm_ik_for_palm(palm)[~np.isnan(ArmHand().arm_ik_for_palm(palm)).any(axis=1)].size > 0


def test_whole_sequence_refusals_name_the_step():
    tracker = VisionTracker(CELL)
    seen(tracker)
    far = (
        SequenceBuilder("far")
        .step(pose="ready")
        .step(name="too far", arm={"op": "mov", "target": [3000.0, 0, 400, 180, 0, 180]})
        .build()
    )
    with pytest.raises(Refused) as error:
        Planner(CELL, tracker).plan(far, START, LO, HI)
    assert error.value.code == "unreachable" and "step 2 (too far)" in error.value.message

    q = np.zeros((4, 5)).tolist()
    q[1][0] = 90.0  # index q2 cannot reach 90 deg
    bad_hand = SequenceBuilder("hand").step(hand={"op": "move", "q": q, "ms": 500}).build()
    with pytest.raises(Refused) as error:
        Planner(CELL, tracker).plan(bad_hand, START, LO, HI)
    assert error.value.code == "out_of_range" and "finger 1 q2 = 90" in error.value.message

    joints = SequenceBuilder("joints").step(arm={"op": "mvj", "target": [0, 0, 200, 0, 0, 0]}).build()
    with pytest.raises(Refused) as error:
        Planner(CELL, tracker).plan(joints, START, LO, HI)
    assert error.value.code == "out_of_range" and "step 1" in error.value.message

    unknown = SequenceBuilder("x").step(shape="jazz-hands").build()
    with pytest.raises(Refused) as error:
        Planner(CELL, tracker).plan(unknown, START, LO, HI)
    assert error.value.code == "bad_request" and "jazz-hands" in error.value.message and "power" in error.value.message


def test_sequences_from_toml_and_json_documents(tmp_path):
    toml = tmp_path / "wave.toml"
    toml.write_text(
        'name = "wave"\n[[steps]]\npose = "ready"\nshape = "open"\n[[steps]]\nshape = "pinch"\nsettle_ms = 100\n'
    )
    sequence = load_sequence(toml)
    assert sequence.name == "wave" and [s.shape for s in sequence.steps] == ["open", "pinch"]
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "bad", "steps": [{"arm": {"op": "mov"}}]}')
    with pytest.raises(SequenceError) as error:
        load_sequence(bad)
    assert "target" in str(error.value)
    steps = Planner(CELL, VisionTracker(CELL)).plan(sequence, START, LO, HI)
    assert steps[0].sync and steps[0].hand_ms == round(steps[0].arm_seconds * 1000)
