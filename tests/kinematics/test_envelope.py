"""The safety envelope's geometry: volumes, capsules along the arm+hand chain, and the
path check, against brute-force answers."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.kinematics import ArmHand
from armhand.kinematics.envelope import (
    Box,
    Cylinder,
    Envelope,
    HalfSpace,
    Workspace,
    flexed_posture,
    read_envelope,
    sample_joint_path,
)
from armhand.kinematics.envelope import _envelope_kernels as kernels
from armhand.kinematics.envelope.check import FINE_STEP_MM, segment_clearance

OPEN = np.zeros((4, 5))
READY = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0]
HOME = [0.0, 0.0, 90.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def envelope() -> Envelope:
    return Envelope.from_file()


def test_volume_clearances_are_distances() -> None:
    box = Box("b", np.array([0.0, 0.0, 0.0]), np.array([10.0, 10.0, 10.0]))
    points = np.array([[5.0, 5.0, 5.0], [13.0, 14.0, 5.0], [5.0, 5.0, -2.0], [1.0, 5.0, 5.0]])
    assert box.clearance(points) == pytest.approx([-5.0, 5.0, 2.0, -1.0])
    cylinder = Cylinder("c", np.array([0.0, 0.0]), 10.0, 0.0, 100.0)
    points = np.array([[20.0, 0.0, 50.0], [0.0, 0.0, 50.0], [13.0, 0.0, 104.0], [0.0, 0.0, 98.0]])
    assert cylinder.clearance(points) == pytest.approx([10.0, -10.0, 5.0, -2.0])
    table = HalfSpace("t", np.array([0.0, 0.0, 1.0]), 0.0)
    assert table.clearance(np.array([[0.0, 0.0, 30.0], [5.0, 5.0, -4.0]])) == pytest.approx([30.0, -4.0])
    room = Workspace(np.array([-100.0] * 3), np.array([100.0] * 3))
    assert room.clearance(np.array([[0.0, 0.0, 0.0], [95.0, 0.0, 0.0], [0.0, 0.0, 120.0]])) == pytest.approx(
        [100.0, 5.0, -20.0])


@pytest.mark.parametrize("volume", [
    Box("box", np.array([-50.0, -40.0, 0.0]), np.array([60.0, 30.0, 90.0])),
    Cylinder("cylinder", np.array([10.0, -5.0]), 35.0, -20.0, 70.0),
])
def test_segment_clearance_never_claims_more_room_than_there_is(volume) -> None:
    """A capsule is refused whenever it truly reaches into the volume, and refused early by
    at most a quarter of its radius: never late, a few mm early at worst."""
    rng = np.random.default_rng(7)
    a = rng.uniform(-200.0, 200.0, (1, 400, 3))
    b = a + rng.normal(0.0, 80.0, (1, 400, 3))
    radius = rng.uniform(8.0, 60.0, 400)
    bound = segment_clearance(volume, a, b, radius, radius)[0]
    t = np.linspace(0.0, 1.0, 4001)
    dense = a[0, :, None, :] + t[None, :, None] * (b - a)[0, :, None, :]
    truth = volume.clearance(dense).min(axis=1)
    refused = bound < radius
    assert np.all(bound <= truth + 1e-6)
    assert np.all(refused[truth < radius])
    assert np.all(truth[refused] < radius[refused] * 1.25 + 1e-6)
    assert 20 < refused.sum() < 380  # the sample exercises both answers


def test_ready_and_home_are_clear(envelope: Envelope) -> None:
    assert envelope.check(READY, OPEN) is None
    assert envelope.check(HOME, OPEN) is None


def test_fingers_pointing_into_the_table_are_refused_with_the_body_named(envelope: Envelope) -> None:
    violation = envelope.check([0.0, 120.0, 60.0, 0.0, 0.0, 0.0], OPEN)
    assert violation is not None and violation.volume == "table"
    assert violation.body.endswith("finger") or violation.body in ("thumb", "palm", "knuckles", "wrist")
    message = violation.message("mov")
    assert "table" in message and violation.body in message and "at its target" in message


def test_the_first_pose_of_a_path_that_enters_is_the_one_reported(envelope: Envelope) -> None:
    """A path from clear to colliding reports the first pose that collides: each pose
    checked alone agrees."""
    path = np.linspace(READY, [0.0, 120.0, 60.0, 0.0, 0.0, 0.0], 40)
    violation = envelope.check(path, OPEN)
    alone = [envelope.check(q, OPEN) is not None for q in path]
    assert violation is not None and violation.poses == 40
    assert violation.pose_index == alone.index(True)
    assert not any(alone[: violation.pose_index])
    assert "% of its path" in violation.message()


def test_the_hand_posture_matters(envelope: Envelope) -> None:
    """Palm facing the table 100 mm above it: the power grasp clears it, the open hand does
    not (its straight thumb points 120 mm out of the palm); the truth from the hand's FK."""
    system = ArmHand()
    # fingers (palm x) along world +y, the inside of the palm (palm y) facing down
    palm = np.array([[0.0, 0.0, -1.0, 350.0], [1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 100.0], [0, 0, 0, 1.0]])
    q, _ = system.arm_ik_best_for_palm(palm, READY)
    power = np.array([[0, 0, 0, 0, 70], [60, 60, 60, 60, 10], [60, 60, 60, 60, 40], [40, 40, 40, 40, 30]], float)
    reach = 10.0 + envelope.margin_mm
    assert system.tips(q, power)[:, 2, 3].min() > reach
    assert system.tips(q, OPEN)[4, 2, 3] < 0.0
    assert envelope.check(q, power) is None
    violation = envelope.check(q, [power, OPEN])
    assert violation is not None and violation.volume == "table"
    assert violation.posture == 1 and violation.body == "thumb"


def test_a_box_keeps_the_arm_out(envelope: Envelope) -> None:
    """The same pose is refused once a box stands where the forearm is."""
    (_, _, _, elbow, wrist), _ = envelope.bodies.arm_chain(np.array([READY]), np.eye(4))
    middle = 0.5 * (elbow[0] + wrist[0])
    walled = Envelope((*envelope.keep_out, Box("crate", middle - 20.0, middle + 20.0)), envelope.workspace,
                      envelope.bodies, envelope.margin_mm)
    violation = walled.check(READY, OPEN)
    assert violation is not None and violation.volume == "crate" and violation.body == "forearm"


def test_the_workspace_keeps_the_hand_in(envelope: Envelope) -> None:
    small = Envelope(envelope.keep_out, Workspace(np.array([-300.0, -300.0, -20.0]), np.array([300.0, 300.0, 900.0])),
                     envelope.bodies, envelope.margin_mm)
    violation = small.check(HOME, OPEN)  # the flange is 435 mm out at home
    assert violation is not None and violation.volume == "workspace"


def test_a_bad_description_is_refused_with_where_and_what(tmp_path) -> None:
    good = Envelope.from_file().source
    assert good.endswith("envelope.toml")
    bad = tmp_path / "cell.toml"
    bad.write_text('[radii]\nwrist = 1\n')
    with pytest.raises(ValueError, match="radii"):
        read_envelope(bad)
    bad.write_text('[[keep_out]]\nname = "x"\nbox = { lo = [0, 0, 0], hi = [0, 1, 1] }\n')
    with pytest.raises(ValueError, match=r"keep_out\[0\] \(x\)\.box: lo must be below hi"):
        read_envelope(bad)
    bad.write_text('[[keep_out]]\nname = "x"\nsphere = { r = 1 }\n')
    with pytest.raises(ValueError, match="give exactly one of half_space, box, cylinder"):
        read_envelope(bad)


# -- paths: sampling and the two passes --------------------------------------------------


def test_samples_are_close_enough_that_no_body_moves_more_than_a_step_between_them(envelope: Envelope) -> None:
    """Dense truth: every capsule end of every pose between two samples is within half the
    step of where it is at the nearest sample."""
    rng = np.random.default_rng(3)
    robot = envelope.bodies.arm
    postures = np.stack([OPEN, flexed_posture(envelope.bodies)])
    for _ in range(20):
        ends = rng.uniform(robot.lower * 0.8, robot.upper * 0.8, (2, 6))
        samples = sample_joint_path(ends, envelope.levers, 20.0)
        assert np.allclose(samples[0], ends[0]) and np.allclose(samples[-1], ends[-1])
        dense = np.linspace(ends[0], ends[1], 2001)
        caps = envelope.bodies.capsules(dense, postures, np.eye(4))
        at_samples = envelope.bodies.capsules(samples, postures, np.eye(4))
        # each dense pose's nearest sample along the line (by joint-space fraction)
        along = np.linspace(0.0, 1.0, len(samples))
        nearest = np.abs(np.linspace(0.0, 1.0, 2001)[:, None] - along[None]).argmin(axis=1)
        moved = np.maximum(np.linalg.norm(caps.a - at_samples.a[nearest], axis=-1),
                           np.linalg.norm(caps.b - at_samples.b[nearest], axis=-1))
        assert moved.max() <= 10.0 + 1e-6  # half the step


def test_a_path_is_refused_where_it_crosses_a_volume_between_its_ends(envelope: Envelope) -> None:
    """A joint move whose ends are clear but whose middle sweeps the forearm through a box."""
    start, end = np.array([-40.0, 30.0, 100.0, 0.0, 45.0, 0.0]), np.array([40.0, 30.0, 100.0, 0.0, 45.0, 0.0])
    (_, _, _, elbow, wrist), _ = envelope.bodies.arm_chain(np.array([READY]), np.eye(4))
    middle = 0.5 * (elbow[0] + wrist[0])
    walled = Envelope((*envelope.keep_out, Box("crate", middle - 20.0, middle + 20.0)), envelope.workspace,
                      envelope.bodies, envelope.margin_mm)
    assert walled.check(np.stack([start, end]), OPEN) is None  # the ends alone are clear
    violation = walled.check_path([start, end], OPEN)
    assert violation is not None and violation.volume == "crate"
    assert 0.2 < violation.fraction < 0.5  # before the middle: the forearm reaches the box's near face
    assert walled.check_path([start, start], OPEN) is None


def test_the_fine_pass_starting_late_finds_what_a_fine_pass_over_the_whole_path_finds(envelope: Envelope) -> None:
    rng = np.random.default_rng(11)
    hand = envelope.hand(np.stack([OPEN, flexed_posture(envelope.bodies)]))
    refused = 0
    for _ in range(60):
        start = np.asarray(READY) + rng.normal(0.0, 10.0, 6)
        end = np.asarray(READY) + [rng.uniform(-60, 60), rng.uniform(10, 60), rng.uniform(-50, 20), 0.0,
                                   rng.uniform(-40, 60), 0.0]
        ends = np.stack([start, end])
        quick = envelope.check_path(ends, hand)
        whole = envelope.check(sample_joint_path(ends, envelope.levers, FINE_STEP_MM), hand,
                               extra_mm=0.5 * FINE_STEP_MM)
        assert (quick is None) == (whole is None)
        if quick is not None:
            refused += 1
            assert (quick.pose_index, quick.poses, quick.volume, quick.body) == (
                whole.pose_index, whole.poses, whole.volume, whole.body)
    assert 5 < refused < 55  # both answers exercised


def test_the_compiled_chain_puts_every_capsule_where_the_numpy_chain_does(envelope: Envelope) -> None:
    rng = np.random.default_rng(5)
    robot = envelope.bodies.arm
    postures = np.stack([OPEN, flexed_posture(envelope.bodies)])
    hand = envelope.hand(postures)
    base = np.eye(4)
    base[:3, 3] = [100.0, -50.0, 20.0]
    bodies = envelope.bodies
    for q in rng.uniform(robot.lower, robot.upper, (30, 6)):
        expected = bodies.capsules(q[None], postures, base)
        a, b = np.empty((len(hand.radius), 3)), np.empty((len(hand.radius), 3))
        kernels.segment_ends(q, bodies.dh_rows, base, bodies.flange_palm, bodies.flange, hand.a, hand.b, a, b)
        np.testing.assert_allclose(a, expected.a[0], atol=1e-9)
        np.testing.assert_allclose(b, expected.b[0], atol=1e-9)
        assert hand.body == expected.body
