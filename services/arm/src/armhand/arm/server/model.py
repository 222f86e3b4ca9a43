"""What the arm server knows about the controller: what it polls and what it has set.

Polled: operation right, servo, joints, pending alarm, OVRD (JPOSF reports it). Set
through the server and remembered (the R-protocol cannot read them back): SPD, JOVRD,
ACCEL, TOOL, BASE. Until set they hold the controller's power-up values (SPD 3500,
JOVRD 100, ACCEL 100,100) and the arm description's TOOL/BASE, which is what a CR1 holds
after power-up; the handshake warns when the polled pose says otherwise.

The pose and FL1 in the state follow from the joints through FK with the current
TOOL/BASE, so the link is spent on JPOSF alone."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from armhand.kinematics import RV2A, MotionParams, matrix_to_xyzabc
from armhand.schemas import arm as msg

__all__ = ["ArmModel", "ArmSettings", "Vector6"]

Vector6 = tuple[float, float, float, float, float, float]
ZERO_POSE: Vector6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ArmSettings:
    spd: float = 3500.0
    ovrd: int = 100
    jovrd: int = 100
    accel: tuple[int, int] = (100, 100)
    tool: Vector6 = ZERO_POSE
    base: Vector6 = ZERO_POSE

    def motion_params(self) -> MotionParams:
        return self._once("_motion_params", lambda: MotionParams(spd=self.spd, ovrd=self.ovrd, jovrd=self.jovrd,
                                                                 acc=self.accel[0], dec=self.accel[1]))

    @property
    def tool_array(self) -> np.ndarray:
        """TOOL as a read-only array (shared: do not write)."""
        return self._once("_tool_array", lambda: _frozen(self.tool))

    @property
    def base_array(self) -> np.ndarray:
        """BASE as a read-only array (shared: do not write)."""
        return self._once("_base_array", lambda: _frozen(self.base))

    def _once(self, name: str, make):
        # Once per settings object (they are immutable): every move and state asks for these.
        cached = self.__dict__.get(name)
        if cached is None:
            cached = make()
            object.__setattr__(self, name, cached)
        return cached


@dataclass
class ArmModel:
    robot: RV2A
    settings: ArmSettings = field(default_factory=ArmSettings)
    control: bool = False
    servo: bool = False
    q: np.ndarray | None = None  # None until the first JPOSF
    alarm: msg.Alarm | None = None
    # The state's joints, pose and FL1 as plain values, for the joints' bytes and the
    # settings they were computed under: an arm at rest publishes ~30 states a second with
    # joints that do not change, and FK plus the conversions were most of a state's cost.
    _posed: tuple[bytes, ArmSettings, list[float], list[float], int] | None = field(
        default=None, init=False, repr=False, compare=False)

    @classmethod
    def for_robot(cls, robot: RV2A) -> ArmModel:
        description = robot.description
        tool = _vector(matrix_to_xyzabc(np.asarray(description.tool)))
        base = _vector(matrix_to_xyzabc(np.asarray(description.base)))
        return cls(robot, ArmSettings(tool=tool, base=base))

    def update_settings(self, **changes) -> None:
        updated = replace(self.settings, **changes)
        if updated != self.settings:  # keep the object when nothing changed: moves compare it
            self.settings = updated

    def pose_and_flag(self, q: np.ndarray | None = None) -> tuple[np.ndarray, int] | None:
        """Tool pose in the world (MELFA vector) and FL1 for `q` (default: the current joints)."""
        q = self.q if q is None else q
        if q is None:
            return None
        T, flag = self.robot.fk(q, tool=self.settings.tool_array, base=self.settings.base_array)
        return matrix_to_xyzabc(T), int(flag)

    def _state_pose(self) -> tuple[list[float], list[float], int | None]:
        """(q, pose, FL1) for the state, FK only when the joints or the settings changed."""
        if self.q is None:
            nan6 = [float("nan")] * 6
            return nan6, list(nan6), None
        key = self.q.tobytes()
        cached = self._posed
        if cached is None or cached[0] != key or cached[1] is not self.settings:
            posed = self.pose_and_flag()
            assert posed is not None  # q is set
            cached = self._posed = (key, self.settings, self.q.tolist(), posed[0].tolist(), posed[1])
        # Copies: a state's lists are its own, whoever holds it.
        return list(cached[2]), list(cached[3]), cached[4]

    def to_state(self, *, connected: bool, moving: bool, fault: str | None = None) -> msg.ArmState:
        s = self.settings
        q, pose, flag = self._state_pose()
        return msg.ArmState(
            connected=connected,
            control=self.control,
            servo=self.servo,
            moving=moving,
            q=q,
            pose=pose,
            flag=flag,
            ovrd=s.ovrd, jovrd=s.jovrd, spd=float(s.spd), accel=list(s.accel),
            tool=list(s.tool), base=list(s.base),
            alarm=self.alarm, fault=fault,
        )  # fmt: skip


def _frozen(values) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


def _vector(values) -> Vector6:
    return tuple(float(v) for v in values)  # type: ignore[return-value]
