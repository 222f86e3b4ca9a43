"""The cell's envelope through real servers on the simulators: the arm server refuses a
path into the table before any byte goes out and takes one that clears it; the coordinator
refuses a sequence whose third step crosses a keep-out box before its first step moves."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from armhand.kinematics.envelope import ARM_LINKS, Envelope, read_envelope
from armhand.kinematics.envelope.bodies import FINGERS
from armhand.runtime import Refused
from tests.envelope.envelope_cell import CELL, envelope_cell
from tests.fixtures.arm_cell import READY_Q

pytestmark = pytest.mark.timeout(120)

OPEN = np.array(CELL.shapes["open"], dtype=float)
# Palm poses with the fingers pointing down (palm x along world -z), above x = 400 mm: the
# open hand's fingertips are 163 mm below the palm.
FINGERS_DOWN = [-90.0, 90.0, 0.0]
ABOVE = [400.0, 0.0, 320.0, *FINGERS_DOWN]
INTO_THE_TABLE = [400.0, 0.0, 150.0, *FINGERS_DOWN]  # fingertips 13 mm under the table's top
CLEAR = [400.0, 0.0, 200.0, *FINGERS_DOWN]  # fingertips 37 mm over it


async def test_a_path_through_the_table_is_refused_naming_the_table_and_the_fingertip(tmp_path, zenoh_endpoint):
    async with envelope_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready(OPEN)
        arm = cell.client.arm
        await arm.mov(ABOVE)
        await arm.wait_stop(timeout_s=20)
        mark = cell.mark()
        for op in (arm.mvs, arm.mov):
            with pytest.raises(Refused) as refused:
                await op(INTO_THE_TABLE)
            message = refused.value.message
            assert refused.value.code == "out_of_range", message
            assert "'table'" in message and any(f"the {finger}" in message for finger in FINGERS), message
            assert "of its path" in message and "nothing was sent" in message, message
            assert "as the hand reports it" in message, message  # the hand's posture from its state
        assert cell.sent_since(mark) == ([], 0)  # not a byte of either move reached the controller

        await arm.mvs(CLEAR)
        await arm.wait_stop(timeout_s=20)
        lines, motions = cell.sent_since(mark)
        assert motions == 1 and any("MVS" in line for line in lines)
        pose = (await arm.get_position()).pose
        np.testing.assert_allclose(pose[:3], CLEAR[:3], atol=0.5)


def crate_envelope(tmp_path) -> Envelope:
    """The packaged envelope plus a 40 mm crate where the forearm is at J1 = 20 deg."""
    plain = Envelope.from_file()
    middle_q = np.array([[20.0, *READY_Q[1:]]])
    (_, _, _, elbow, wrist), _ = plain.bodies.arm_chain(middle_q, np.eye(4))
    centre = 0.5 * (elbow[0] + wrist[0])
    lo, hi = centre - 20.0, centre + 20.0
    text = resources.files("armhand.kinematics").joinpath("data", "envelope.toml").read_text()
    text += (f'\n[[keep_out]]\nname = "crate"\nbox = {{ lo = [{lo[0]:.1f}, {lo[1]:.1f}, {lo[2]:.1f}], '
             f"hi = [{hi[0]:.1f}, {hi[1]:.1f}, {hi[2]:.1f}] }}\n")
    path = tmp_path / "cell-envelope.toml"
    path.write_text(text)
    return read_envelope(path)


STEPS = [[-20.0, 40.0, 90.0, 0.0, 45.0, 0.0], list(READY_Q), [40.0, *READY_Q[1:]]]


async def test_the_coordinator_refuses_a_sequence_whose_third_step_crosses_a_box_before_step_1_moves(
        tmp_path, zenoh_endpoint):
    envelope = crate_envelope(tmp_path)
    # The first two legs clear the crate; the third sweeps the forearm through it.
    legs = list(zip([READY_Q, *STEPS[:-1]], STEPS, strict=True))
    assert [envelope.check_path([a, b], OPEN) is None for a, b in legs] == [True, True, False]
    sequence = {"name": "three legs", "steps": [{"name": f"leg {i + 1}", "arm": {"op": "mvj", "target": q}}
                                                for i, q in enumerate(STEPS)]}
    async with envelope_cell(tmp_path, zenoh_endpoint, envelope) as cell:
        await cell.ready(OPEN)
        before = await cell.client.arm.get_joints()
        mark = cell.mark()
        with pytest.raises(Refused) as refused:
            await cell.client.coord.run(sequence=sequence)
        message = refused.value.message
        assert refused.value.code == "out_of_range", message
        assert message.startswith("step 3 (leg 3): mvj would bring the ") and "'crate'" in message, message
        assert any(f"the {link}" in message for link in ARM_LINKS) and "nothing was moved" in message, message
        assert cell.sent_since(mark) == ([], 0)  # step 1 never moved: no line, no motion
        assert await cell.client.arm.get_joints() == pytest.approx(before, abs=1e-6)

        # The arm server holds the same envelope: the third leg alone is refused there too.
        await cell.client.arm.mvj(STEPS[1])
        await cell.client.arm.wait_stop(timeout_s=20)
        with pytest.raises(Refused) as refused:
            await cell.client.arm.mvj(STEPS[2])
        assert refused.value.code == "out_of_range" and "'crate'" in refused.value.message
