"""The coordinator's up-front check of the hand's servo positions (pure planning, no
devices): a sequence that would give a servo with no known position a timed move is
refused before step 1, with the hand server's sentence and the step named."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.hand_positioning import check_hand_positioned
from armhand.coordinator.planning import ArmStart, Planner
from armhand.coordinator.sequences import SequenceBuilder
from armhand.coordinator.vision import VisionTracker
from armhand.hand.calibration_file import default_calibration
from armhand.runtime import Refused
from armhand.schemas.hand import HandServo, unpositioned_refusal

CELL = load_cell_config()
CAL = default_calibration()
START = ArmStart(q=np.array([0.0, 30.0, 100.0, 0.0, 45.0, 0.0]))
EVERY_SERVO = [HandServo(finger=j.finger, joint=j.joint, channel=j.channel, name=str(j.id)) for j in CAL.joints]
ELSEWHERE = [0.0, 20.0, 110.0, 10.0, 35.0, 20.0]


def planned(builder: SequenceBuilder):
    return Planner(CELL, VisionTracker(CELL)).plan(builder.build(), START, CAL.usable_lo, CAL.usable_hi)


def test_a_first_timed_hand_step_is_refused_naming_the_step_and_the_servos():
    steps = planned(SequenceBuilder("grab").step(pose="ready").step(name="grab", shape="power"))
    with pytest.raises(Refused) as error:
        check_hand_positioned(steps, EVERY_SERVO)
    message = error.value.message
    assert error.value.code == "not_ready" and message.startswith("step 2 (grab): ")
    assert "finger 1 (index) q2 (channel 15)" in message and "home" in message and "nothing was moved" in message
    assert unpositioned_refusal(EVERY_SERVO) in message  # the hand server's own sentence
    check_hand_positioned(steps, [])  # every servo positioned: nothing to say


def test_a_synchronised_step_is_timed_even_with_ms_0():
    q = np.full((4, 5), None).tolist()
    q[1][1] = 40.0  # middle q2 only
    steps = planned(SequenceBuilder("s").step(arm={"op": "mvj", "target": ELSEWHERE}, hand={"op": "move", "q": q,
                                                                                             "ms": 0}))
    with pytest.raises(Refused) as error:
        check_hand_positioned(steps, EVERY_SERVO)
    assert "finger 2 (middle) q2 (channel 12)" in error.value.message
    assert "channel 15" not in error.value.message  # only the servos the step moves


def test_home_or_an_untimed_move_positions_the_servos_for_the_later_steps():
    homed = planned(SequenceBuilder("h").step(hand={"op": "home"}).step(arm={"op": "mvj", "target": ELSEWHERE},
                                                                        shape="power"))
    check_hand_positioned(homed, EVERY_SERVO)

    thumb_q1 = [s for s in EVERY_SERVO if s.channel == 31]
    jumped = planned(SequenceBuilder("j").step(hand={"op": "move_pulses", "pw": {"31": 1280}, "ms": 0})
                     .step(hand={"op": "move_pulses", "pw": {"31": 1500}}))
    check_hand_positioned(jumped, thumb_q1)
    with pytest.raises(Refused) as error:  # move_pulses' default time is a time
        check_hand_positioned(jumped[1:], thumb_q1)
    assert "finger 5 (thumb) q1 (channel 31)" in error.value.message


def test_home_cannot_start_together_with_an_arm_move():
    steps = planned(SequenceBuilder("h").step(name="both", arm={"op": "mvj", "target": ELSEWHERE},
                                              hand={"op": "home"}))
    with pytest.raises(Refused) as error:
        check_hand_positioned(steps, [])
    assert error.value.code == "bad_request" and "step 1 (both)" in error.value.message
    apart = planned(SequenceBuilder("h").step(arm={"op": "mvj", "target": ELSEWHERE}, hand={"op": "home"}, sync=False))
    check_hand_positioned(apart, EVERY_SERVO)
