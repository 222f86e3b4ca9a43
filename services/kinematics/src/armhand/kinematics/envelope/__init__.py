"""A cell's safety envelope: keep-out volumes and a workspace box in the world, checked
against the arm's links and the hand's palm and fingers along sampled paths.

    from armhand.kinematics.envelope import Envelope
    envelope = Envelope.from_file()           # data/envelope.toml, or a path
    violation = envelope.check(q_path, [J_now, J_commanded])       # at these poses
    violation = envelope.check_path([q_from, q_to], postures, base)  # anywhere between them
    if violation: print(violation.message("mvs"))
"""

from .bodies import ARM_LINKS, HAND_PARTS, BodyModel
from .check import Envelope, HandSegments, Violation
from .description import read_envelope
from .sampling import doubt_postures, flexed_posture, lever_arms, open_posture, postures_for, sample_joint_path
from .volumes import Box, Cylinder, HalfSpace, Workspace

__all__ = ["ARM_LINKS", "HAND_PARTS", "BodyModel", "Box", "Cylinder", "Envelope", "HalfSpace", "HandSegments",
           "Violation", "Workspace", "doubt_postures", "flexed_posture", "lever_arms", "open_posture", "postures_for",
           "read_envelope", "sample_joint_path"]
