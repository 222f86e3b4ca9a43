"""Resolve and check a whole sequence before the first move.

Every step's named pose, hand shape and vision target becomes a plain device command; the
arm's path is followed through the motion model from the joints the arm will have at that
step (so reachability, joint limits and durations are known up front); hand matrices are
checked against the usable ranges the hand server reports; every step's path goes
against the cell's safety envelope with the hand before and after the step
(envelope_steps). Any problem refuses the whole sequence, naming the step."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np

from armhand.coordinator.cell_config import CellConfig, CellConfigError
from armhand.coordinator.envelope_steps import StepEnvelope
from armhand.coordinator.vision import VisionTracker
from armhand.kinematics import RV2A, OutOfRangeError, UnreachableError, as_transform, matrix_to_xyzabc, xyzabc_to_matrix
from armhand.kinematics.envelope import Envelope
from armhand.kinematics.motion import MotionParams, plan, track_joints
from armhand.runtime import Refused
from armhand.schemas.coord import Sequence, Step

MOTION_OPS = {"mov", "mvs", "mvj", "mvt", "mvr", "mvr2", "mvr3", "mvc"}
# The hand ops that take a duration (`home` moves without one).
_TIMED_HAND_OPS = ("move", "move_pulses")
PATH_SAMPLES = 50


@dataclass
class ArmStart:
    """What the plan starts from: the arm's state when the sequence is run, and the hand's
    posture (4x5, NaN = no known position; None: no fresh state from a connected hand)."""

    q: np.ndarray
    tool: Any = None
    base: Any = None
    params: MotionParams = field(default_factory=MotionParams)
    hand: np.ndarray | None = None


@dataclass(frozen=True)
class PlannedStep:
    index: int
    name: str
    arm: dict[str, Any] | None
    hand: dict[str, Any] | None
    sync: bool
    settle_ms: int
    arm_seconds: float  # predicted duration of the arm part (0 when it does not move)
    hand_ms: int | None
    # The arm's path is clear whatever the hand's posture (open or fully flexed): the arm
    # server will take the move while a hand move still runs.
    arm_clear_of_any_hand: bool = False
    # A check step's VisionCheck as a map (no arm or hand part then).
    check: dict[str, Any] | None = None

    @property
    def seconds(self) -> float:
        hand_s = (self.hand_ms or 0) / 1000.0 if self.hand else 0.0
        return max(self.arm_seconds, hand_s) + self.settle_ms / 1000.0


def _label(index: int, step: Step) -> str:
    return f"step {index + 1}" + (f" ({step.name})" if step.name else "")


def _step_error(index: int, step: Step, code: str, reason: str) -> Refused:
    return Refused(code, f"{_label(index, step)}: {reason}; nothing was moved")


class Planner:
    def __init__(self, cell: CellConfig, vision: VisionTracker, robot: RV2A | None = None,
                 envelope: Envelope | None = None) -> None:
        self.cell = cell
        self.vision = vision
        self.robot = robot or RV2A()
        self.envelope = envelope if envelope is not None else Envelope.from_file()

    def plan(
        self, sequence: Sequence, start: ArmStart, hand_lo: np.ndarray | None, hand_hi: np.ndarray | None
    ) -> list[PlannedStep]:
        q, tool, base, params = np.array(start.q, dtype=float), start.tool, start.base, start.params
        planned = []
        envelope = StepEnvelope(self.envelope, start.hand, hand_lo, hand_hi)
        # Detections are judged fresh as of the moment planning begins: following the earlier
        # steps' paths takes time that must not age the later steps' targets.
        seen_at = time.time()
        for index, step in enumerate(sequence.steps):
            try:
                arm = self._arm_command(step, seen_at)
                hand = self._hand_command(step, hand_lo, hand_hi)
                check = self._check(step)
            except (CellConfigError, ValueError) as error:
                raise _step_error(index, step, "bad_request", str(error)) from None
            except Refused as error:
                raise _step_error(index, step, error.code, error.message) from None
            seconds = 0.0
            path = q[None]
            moves = hand is not None
            if arm is not None:
                op = arm["op"]
                if op in MOTION_OPS:
                    moves = True
                    try:
                        seconds, path = self._follow(op, arm, q, tool, base, params)
                        q = path[-1]
                    except UnreachableError as error:
                        raise _step_error(index, step, "unreachable", str(error)) from None
                    except OutOfRangeError as error:
                        raise _step_error(index, step, "out_of_range", str(error)) from None
                    except ValueError as error:
                        raise _step_error(index, step, "bad_request", str(error)) from None
                elif op == "tool":
                    tool = _frame(arm["target"], "P_NTOOL")
                elif op == "base":
                    base = _frame(arm["target"], "P_NBASE")
                elif op in ("spd", "ovrd", "jovrd", "accel"):
                    params = _with_setting(params, arm)
            clear_of_any_hand = False
            if moves:
                what = arm["op"] if arm is not None and arm["op"] in MOTION_OPS else "the hand's move"
                refused = envelope.step(_label(index, step), what, path, hand, base)
                if refused is not None:
                    raise _step_error(index, step, "out_of_range", refused)
                clear_of_any_hand = arm is not None and arm["op"] in MOTION_OPS and envelope.clear_with_any_hand(
                    path, base)
            sync = step.sync if step.sync is not None else (arm is not None and hand is not None)
            hand_ms = None
            if hand is not None and hand["op"] in _TIMED_HAND_OPS:
                hand_ms = hand.get("ms")
                if hand_ms is None:
                    hand_ms = round(seconds * 1000) if sync and seconds > 0 else 1000
                    hand = {**hand, "ms": hand_ms}
            planned.append(
                PlannedStep(index, step.name or f"step {index + 1}", arm, hand, sync, step.settle_ms, seconds, hand_ms,
                            clear_of_any_hand, check)
            )
        return planned

    # -- parts --------------------------------------------------------------------------

    def _arm_command(self, step: Step, seen_at: float) -> dict[str, Any] | None:
        if step.arm is not None:
            return msgspec.to_builtins(step.arm)
        if step.pose is not None:
            return self.cell.pose(step.pose).command()
        if step.vision is not None:
            target = step.vision
            offset = target.offset
            if offset is None:
                shape = step.shape or self.cell.pick_shape
                offset = self.cell.grasp_offset(shape)
            seen = self.vision.find(target.label, target.camera, now=seen_at)
            palm = seen.world @ xyzabc_to_matrix(np.asarray(offset, dtype=float))
            command: dict[str, Any] = {"op": target.op, "target": matrix_to_xyzabc(palm).tolist()}
            if target.flag is not None:
                command["flag"] = target.flag
            return command
        return None

    def _hand_command(self, step: Step, lo: np.ndarray | None, hi: np.ndarray | None) -> dict[str, Any] | None:
        if step.hand is not None:
            command = msgspec.to_builtins(step.hand)
        elif step.shape is not None:
            command = {"op": "move", "q": self.cell.shape(step.shape)}
        else:
            return None
        if command["op"] == "move" and lo is not None and not command.get("clamp"):
            q = np.array([[np.nan if v is None else v for v in row] for row in command["q"]], dtype=float)
            bad = ~np.isnan(q) & ((q < lo - 1e-9) | (q > hi + 1e-9))
            for j, f in zip(*np.nonzero(bad), strict=True):
                raise Refused(
                    "out_of_range",
                    f"hand finger {f + 1} q{j + 1} = {q[j, f]:g} deg is outside its usable range "
                    f"{lo[j, f]:.4g}..{hi[j, f]:.4g} deg",
                )
        return command

    def _check(self, step: Step) -> dict[str, Any] | None:
        if step.check is None:
            return None
        if step.check.camera is not None:
            self.cell.camera(step.check.camera)  # refuses a camera the cell does not know
        return msgspec.to_builtins(step.check)

    def _follow(
        self, op: str, arm: dict, q: np.ndarray, tool: Any, base: Any, params: MotionParams
    ) -> tuple[float, np.ndarray]:
        """Duration of the move and the joints it goes through ((K, 6), the last where it
        ends: a joint move's two ends, or samples of a Cartesian path); raises if it cannot
        be made."""
        target = arm["target"]
        if isinstance(target, str) or (
            op in ("mvr", "mvr2", "mvr3", "mvc") and any(isinstance(t, str) for t in target)
        ):
            raise ValueError(f"{op} to variable {target!r} cannot be checked or timed here; give a vector or a 4x4")
        if op == "mvt":  # relative to the current tool frame
            T0, _ = self.robot.fk(q, tool=tool, base=base)
            op, target = ("mvs" if arm.get("straight") else "mov"), T0 @ as_transform(np.asarray(target, dtype=float))
        else:
            target = np.asarray(target, dtype=float)
        motion = plan(op, q, target, params, self.robot, tool, base, arm.get("flag"))
        if op in ("mov", "mvj"):
            return motion.duration, np.stack([q, motion.sample(motion.duration)])
        t = np.linspace(0.0, motion.duration, PATH_SAMPLES)
        track = track_joints(motion, t, q, self.robot, tool, base)
        if track.first_invalid is not None:
            raise UnreachableError(
                f"the {op} path leaves the workspace or a joint limit {t[track.first_invalid]:.2f} s into the move"
            )
        return motion.duration, track.q


def _frame(target: Any, reset_name: str) -> Any:
    if isinstance(target, str):
        if target == reset_name:
            return None
        raise ValueError(
            f"a {reset_name[2:].lower()} given as variable {target!r} cannot be followed here; give a vector or a 4x4"
        )
    return np.asarray(target, dtype=float)


def _with_setting(params: MotionParams, command: dict[str, Any]) -> MotionParams:
    op = command["op"]
    values = {
        "spd": params.spd,
        "ovrd": params.ovrd,
        "jovrd": params.jovrd,
        "acc": params.acc,
        "dec": params.dec,
        "rot_spd": params.rot_spd,
    }
    if op == "accel":
        values["acc"] = command["acc"]
        values["dec"] = command.get("dec") or command["acc"]
    else:
        values[op] = command["value"]
    return MotionParams(**values)
