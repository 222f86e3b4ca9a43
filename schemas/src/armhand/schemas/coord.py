"""Coordinator messages: sequences, commands, progress."""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec
from msgspec import Meta

from armhand.schemas import checks
from armhand.schemas.arm import ArmCommand
from armhand.schemas.common import Command, Flag, Message, Reply, Vec6
from armhand.schemas.hand import HandCommand


class VisionTarget(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """Extension: take the arm's target from the latest detection of `label`.

    The object's pose (camera frame) goes to the world through the camera's configured
    extrinsics, then `offset` (a MELFA vector in the object frame, default: the grasp offset
    of the step's hand shape) gives the palm target. Detections older than the coordinator's
    `max_age_s` are refused."""

    label: Annotated[str, Meta(min_length=1, max_length=64)]
    camera: str | None = None
    offset: Vec6 | None = None
    op: Literal["mov", "mvs"] = "mov"
    flag: Flag | None = None

    def __post_init__(self) -> None:
        if self.offset is not None:
            checks.finite("offset", self.offset)


class VisionCheck(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """Extension: a step that checks from vision where an object is, once every earlier
    step's moves have ended (and their settle time has passed).

    The first detection of `label` taken after that moment (on `camera`, or any camera),
    mapped into the world, must lie within `within_mm` of `at` (an object pose in the world,
    MELFA vector; only its position is compared). A miss, or no fresh detection within the
    coordinator's wait, fails the sequence: it ends `aborted`, its reason `check_failed: ...`
    naming the distance. The result goes into CoordState.checks either way."""

    label: Annotated[str, Meta(min_length=1, max_length=64)]
    camera: str | None = None
    at: Vec6
    within_mm: Annotated[float, Meta(gt=0, le=1000)] = 10.0

    def __post_init__(self) -> None:
        checks.finite("at", self.at)


class Step(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """One step: an arm part, a hand part, or both; or a check alone.

    Extensions: `pose` (a named arm pose: MOV to it), `shape` (a named hand shape: a hand
    move to it) and `vision` (the arm target from a detection) stand in for `arm` / `hand`
    and are resolved by the coordinator before the sequence starts; `check` (where vision
    sees an object, see VisionCheck) makes a step of its own, with no arm or hand part."""

    name: str | None = None
    arm: ArmCommand | None = None
    hand: HandCommand | None = None
    pose: str | None = None
    shape: str | None = None
    vision: VisionTarget | None = None
    sync: bool | None = None
    """Default true when both parts are present: start together, finish together."""
    settle_ms: Annotated[int, Meta(ge=0, le=600_000)] = 0
    check: VisionCheck | None = None

    def __post_init__(self) -> None:
        arm_parts = sum(x is not None for x in (self.arm, self.pose, self.vision))
        hand_parts = sum(x is not None for x in (self.hand, self.shape))
        if arm_parts > 1:
            raise ValueError("give at most one of arm, pose and vision in a step")
        if hand_parts > 1:
            raise ValueError("give at most one of hand and shape in a step")
        if self.check is not None:
            if arm_parts + hand_parts:
                raise ValueError("a check step has no arm or hand part: give the check a step of its own")
            return
        if arm_parts + hand_parts == 0:
            raise ValueError("a step needs an arm part (arm, pose or vision), a hand part (hand or shape), both, "
                             "or a check alone")


class Sequence(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    name: Annotated[str, Meta(min_length=1, max_length=128)]
    steps: Annotated[list[Step], Meta(min_length=1, max_length=10_000)]


class StepTime(msgspec.Struct, kw_only=True, forbid_unknown_fields=False):
    """Extension: one step's predicted and measured time, as the coordinator saw it (seconds
    since the sequence started). `predicted_s` is the step's duration as the devices
    predicted it when they accepted it (the arm server's motion model, the hand's move time;
    the planner's figure until then), its settle time included; `measured_s` runs from the
    step's start (its `start_at`, or the acceptance of its first move) to when its end was
    known (every move seen ended, then its settle time)."""

    name: str
    predicted_s: float
    started_s: float | None = None
    measured_s: float | None = None


class CheckResult(msgspec.Struct, kw_only=True, forbid_unknown_fields=False):
    """Extension: the outcome of a check step (see VisionCheck)."""

    name: str
    """the step's name"""
    label: str
    ok: bool
    error_mm: float | None = None
    """how far the object was seen from where it was expected (None: not seen)"""
    limit_mm: float
    message: str
    """a sentence saying what was seen, and on a miss what was accepted"""


class CoordState(Message, kw_only=True):
    state: str = "idle"
    """idle, validating, running, done, aborted"""
    sequence: str | None = None
    step: int = 0
    steps: int = 0
    elapsed_s: float = 0.0
    remaining_s: float | None = None
    reason: str | None = None
    predicted_s: float | None = None
    """Extension: the whole sequence's predicted time (the sum of its steps')."""
    step_times: list[StepTime] = msgspec.field(default_factory=list)
    """Extension: per step, predicted against measured (steps not started yet: no start)."""
    checks: list[CheckResult] = msgspec.field(default_factory=list)
    """Extension: the check steps' results so far, in step order."""


class CoordStatusReply(Reply, kw_only=True):
    state: CoordState


class RunReply(Reply, kw_only=True):
    sequence: str
    steps: int
    predicted_s: float | None = None


class CoordStopReply(Reply, kw_only=True):
    was_running: bool


# A run is answered once the whole sequence has been checked (every step's targets and
# timing); that can take this long on a slow machine.
RUN_REPLY_TIMEOUT_S = 30.0


class Run(Command, tag="run"):
    reply = RunReply
    sequence: Sequence | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        if (self.sequence is None) == (self.name is None):
            raise ValueError("give exactly one of sequence (a document) and name (a stored sequence)")

    def reply_timeout_s(self) -> float | None:
        return RUN_REPLY_TIMEOUT_S


class CoordStop(Command, tag="stop"):
    reply = CoordStopReply


class CoordStatus(Command, tag="status"):
    reply = CoordStatusReply
    reads = True


CoordCommand = Run | CoordStop | CoordStatus
COORD_COMMANDS = (Run, CoordStop, CoordStatus)
