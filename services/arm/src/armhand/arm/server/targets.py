"""Position targets, from the wire to MELFA: the expression a statement names, the pose it
denotes (for validation before the wire) and the temporary variable to set first.

A target is a variable name (`P1`, `P1*P3`, `P_CURR`), a MELFA vector or a 4x4. Vectors
and matrices go to the controller through temporary variables this server owns (`PAH1`..
`PAH3`, `JAH1`), set with `EXECPAH1=(...)(FL1,0)` before the statement that uses them (right before it,
or, for a move queued behind a running one, while that one runs: the controller serves
assignments during RUN, and a running statement evaluated its target when it started).
Names must be ones this server assigned (`VariableMirror` keeps their values), or
system variables whose value it knows: a variable set by someone else cannot be checked,
so it is refused rather than sent blind."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armhand.arm.protocol import Command, CopyJoints, CopyPosition, LocalProtocolError, SetJoints, SetPosition
from armhand.arm.protocol.wire_format import check_joint_name, check_position_expression
from armhand.arm.server.model import ArmSettings
from armhand.kinematics import FL1_NAMES, matrix_to_xyzabc, xyzabc_to_matrix
from armhand.runtime import Refused

__all__ = [
    "RESERVED_NAMES", "TEMPORARY_JOINTS", "TEMPORARY_POSITIONS", "JointTarget", "KnownPose", "PoseTarget",
    "VariableMirror", "describe_pose", "literal_pose", "posture", "resolve_frame", "resolve_joints", "resolve_pose",
    "resolve_relative",
]  # fmt: skip

TEMPORARY_POSITIONS = ("PAH1", "PAH2", "PAH3")
TEMPORARY_JOINTS = "JAH1"
RESERVED_NAMES = frozenset((*TEMPORARY_POSITIONS, TEMPORARY_JOINTS))
_ZERO = np.zeros(6)
_FRAME_RESETS = {"tool": "P_NTOOL", "base": "P_NBASE"}


def posture(flag: int) -> str:
    """'RAN (FL1=7)'."""
    return f"{FL1_NAMES[flag]} (FL1={flag})"


def describe_pose(xyzabc, flag: int | None = None) -> str:
    text = "(" + ", ".join(f"{v:.2f}" for v in np.asarray(xyzabc, dtype=float)) + ")"
    return text if flag is None else f"{text} {posture(flag)}"


@dataclass(frozen=True)
class KnownPose:
    xyzabc: np.ndarray
    flag: int | None  # None: not given, the controller picks the posture of least travel


@dataclass(frozen=True)
class PoseTarget:
    expression: str  # what the MELFA statement names: P1, P1*P3, PAH1, P_CURR*PAH1
    xyzabc: np.ndarray  # the pose it denotes (tool in world)
    flag: int | None
    setup: tuple[Command, ...]  # temporary variables to set first
    label: str  # for messages and events


@dataclass(frozen=True)
class JointTarget:
    expression: str
    q: np.ndarray
    setup: tuple[Command, ...]
    label: str


class VariableMirror:
    """The P and J variables this server assigned on the controller, as it assigned them."""

    def __init__(self) -> None:
        self.positions: dict[str, KnownPose] = {}
        self.joints: dict[str, np.ndarray] = {}
        # +1 on every assignment the controller accepted: a move checked against the
        # variables at one count must be checked again if it is sent at another.
        self.generation = 0

    def position(self, name: str, current: KnownPose | None, settings: ArmSettings) -> KnownPose:
        if name == "P_CURR":
            if current is None:
                raise Refused("not_ready", "the current pose is not known yet (no joint report from the controller)")
            return current
        system = {"P_NTOOL": _ZERO, "P_NBASE": _ZERO, "P_TOOL": settings.tool_array, "P_BASE": settings.base_array}
        if name in system:
            return KnownPose(system[name], None)
        known = self.positions.get(name)
        if known is None:
            raise Refused(
                "bad_request",
                f"{name} was not set through this server, so it cannot be checked before "
                f"the move; set it first with set_position (name {name!r}, a target or current: true)",
            )
        return known

    def joint_values(self, name: str, current_q: np.ndarray | None) -> np.ndarray:
        if name == "J_CURR":
            if current_q is None:
                raise Refused("not_ready", "the current joints are not known yet (no joint report from the controller)")
            return current_q
        known = self.joints.get(name)
        if known is None:
            raise Refused("bad_request", f"{name} was not set through this server, so it cannot be checked before "
                                         f"the move; set it first with set_joints (name {name!r}, q or current: true)")
        return known

    def holds(self, command: Command) -> bool:
        """Whether the controller already holds what this literal assignment would write
        (as this server last wrote it): a move checked again need not write it again."""
        if isinstance(command, SetPosition):
            known = self.positions.get(command.name)
            return (known is not None and known.flag == command.flag1
                    and np.array_equal(known.xyzabc, np.array(command.pose, dtype=float)))
        if isinstance(command, SetJoints):
            q = self.joints.get(command.name)
            return q is not None and np.array_equal(q, np.array(command.q, dtype=float))
        return False

    def record(self, command: Command) -> None:
        """Remember a literal assignment the controller accepted."""
        if isinstance(command, (SetPosition, SetJoints, CopyPosition, CopyJoints)):
            self.generation += 1
        if isinstance(command, SetPosition):
            self.positions[command.name] = KnownPose(np.array(command.pose, dtype=float), command.flag1)
        elif isinstance(command, SetJoints):
            self.joints[command.name] = np.array(command.q, dtype=float)


def _command(build, *args) -> Command:
    try:
        return build(*args)
    except LocalProtocolError as error:
        raise Refused("bad_request", str(error)) from None


def _expression(text: str, what: str) -> str:
    try:
        return check_position_expression(text, what)
    except LocalProtocolError as error:
        raise Refused("bad_request", str(error)) from None


def literal_pose(value) -> np.ndarray:
    """A MELFA vector from a vector or a 4x4 (the schema checked shape and finiteness),
    rounded as the 3-decimal literal the controller will receive."""
    array = np.asarray(value, dtype=np.float64)
    vector = matrix_to_xyzabc(array) if array.shape == (4, 4) else array
    return np.round(vector, 3)


def resolve_pose(target, flag: int | None, temporary: str, mirror: VariableMirror,
                 current: KnownPose | None, settings: ArmSettings, what: str = "target") -> PoseTarget:
    if isinstance(target, str):
        expression = _expression(target, what)
        factors = [mirror.position(name, current, settings) for name in expression.split("*")]
        if len(factors) == 2:
            T = xyzabc_to_matrix(factors[0].xyzabc) @ xyzabc_to_matrix(factors[1].xyzabc)
            # Pa*Pb keeps Pa's flags: P_CURR*P9 keeps the current posture.
            known = KnownPose(matrix_to_xyzabc(T), factors[0].flag)
        else:
            known = factors[0]
        if flag is not None and flag != known.flag:
            carried = "no FL1" if known.flag is None else posture(known.flag)
            raise Refused("bad_request", f"{what} {expression} carries {carried}; a flag applies to a vector or 4x4 "
                                         f"target (or set_position {expression} with flag {flag} first)")
        return PoseTarget(expression, np.asarray(known.xyzabc, dtype=float), known.flag, (), expression)
    xyzabc = literal_pose(target)
    setup = _command(SetPosition, temporary, xyzabc.tolist(), flag)
    return PoseTarget(temporary, xyzabc, flag, (setup,), describe_pose(xyzabc, flag))


def resolve_relative(target, mirror: VariableMirror, current: KnownPose | None, settings: ArmSettings) -> PoseTarget:
    """MVT: `target` seen from the current tool frame, sent as `P_CURR*<target>`."""
    if current is None:
        raise Refused("not_ready", "the current pose is not known yet (no joint report from the controller)")
    if isinstance(target, str):
        name = _expression(target, "target")
        if "*" in name:
            raise Refused(
                "bad_request",
                f"an mvt target is one variable, a vector or a 4x4 (it is sent as P_CURR*{name}); "
                "set_position the product first",
            )
        relative, setup, label = mirror.position(name, current, settings).xyzabc, (), name
    else:
        relative = literal_pose(target)
        name, label = TEMPORARY_POSITIONS[0], describe_pose(relative)
        setup = (_command(SetPosition, name, relative.tolist(), None),)
    T = xyzabc_to_matrix(current.xyzabc) @ xyzabc_to_matrix(relative)
    return PoseTarget(f"P_CURR*{name}", matrix_to_xyzabc(T), current.flag, setup, f"P_CURR*{label}")


def resolve_joints(target, mirror: VariableMirror, current_q: np.ndarray | None) -> JointTarget:
    if isinstance(target, str):
        try:
            name = check_joint_name(target, "target")
        except LocalProtocolError as error:
            raise Refused("bad_request", str(error)) from None
        return JointTarget(name, np.asarray(mirror.joint_values(name, current_q), dtype=float), (), name)
    # Rounded as the 3-decimal literal the controller receives (plain floats: this is on
    # the path of every mvj, and six numbers are quicker without numpy).
    values = [round(float(v), 3) for v in target]
    setup = _command(SetJoints, TEMPORARY_JOINTS, values)
    return JointTarget(TEMPORARY_JOINTS, np.array(values), (setup,), "(" + ", ".join(f"{v:.2f}" for v in values) + ")")


def resolve_frame(target, kind: str, mirror: VariableMirror, current: KnownPose | None,
                  settings: ArmSettings) -> tuple[str, np.ndarray, tuple[Command, ...]]:
    """TOOL / BASE: zeros (or P_NTOOL / P_NBASE) reset; a variable, a vector or a 4x4."""
    if isinstance(target, str):
        name = _expression(target, kind)
        if "*" in name:
            raise Refused("bad_request", f"a {kind} frame is one variable, a vector or a 4x4")
        return name, np.asarray(mirror.position(name, current, settings).xyzabc, dtype=float), ()
    xyzabc = literal_pose(target)
    if np.allclose(xyzabc, 0.0, atol=1e-9):
        return _FRAME_RESETS[kind], np.zeros(6), ()
    name = TEMPORARY_POSITIONS[0]
    return name, xyzabc, (_command(SetPosition, name, xyzabc.tolist(), None),)
