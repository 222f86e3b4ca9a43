"""Kinematics queries (`P/kin/...`). Items may be batched: one item or a list."""

from __future__ import annotations

from typing import Annotated, Any, Literal, cast

from msgspec import Meta

from armhand.schemas import checks
from armhand.schemas.common import HandJoints, Reply, Request

Nested = list[float | list[float | list[float | list[float]]]]
OptionalPose = list[float | list[float]] | None
MAX_BATCH = 100_000


def _pose_option(name: str, value: Any) -> None:
    if value is not None:
        checks.pose(name, value)


class ArmFkRequest(Request):
    q: Nested
    tool: OptionalPose = None
    base: OptionalPose = None

    def __post_init__(self) -> None:
        checks.batch_of("q", self.q, {(6,)})
        _check_batch_size("q", self.q, (6,))
        _pose_option("tool", self.tool)
        _pose_option("base", self.base)


class ArmIkRequest(Request):
    target: Nested
    tool: OptionalPose = None
    base: OptionalPose = None

    def __post_init__(self) -> None:
        shape, batched = checks.batch_of("target", self.target, {(6,), (4, 4)})
        _check_batch_size("target", self.target, shape)
        for i, item in enumerate(self.target if batched else [self.target]):
            if shape == (4, 4):  # batch_of checked it: a 4x4 of numbers
                checks.homogeneous(f"target[{i}]" if batched else "target", cast("list[list[float]]", item))
        _pose_option("tool", self.tool)
        _pose_option("base", self.base)


class ArmDurationRequest(Request):
    from_q: Annotated[list[float], Meta(min_length=6, max_length=6)]
    op: Literal["mov", "mvs"]
    target: list[float | list[float]]
    spd: Annotated[float, Meta(gt=0, le=3500)] | None = None
    ovrd: Annotated[int, Meta(ge=1, le=100)] = 100
    jovrd: Annotated[int, Meta(ge=1, le=100)] = 100
    acc: Annotated[int, Meta(ge=1, le=400)] = 100
    dec: Annotated[int, Meta(ge=1, le=400)] = 100
    flag: Annotated[int, Meta(ge=0, le=7)] | None = None
    tool: OptionalPose = None
    base: OptionalPose = None

    def __post_init__(self) -> None:
        checks.finite("from_q", self.from_q)
        checks.pose("target", self.target)
        _pose_option("tool", self.tool)
        _pose_option("base", self.base)


class HandFkRequest(Request):
    q: HandJoints

    def __post_init__(self) -> None:
        checks.finite("q", self.q)


class HandIkRequest(Request):
    T: list[list[list[float]]] | None = None
    gen: list[list[float]] | None = None

    def __post_init__(self) -> None:
        if (self.T is None) == (self.gen is None):
            raise ValueError("give exactly one of T (five 4x4 fingertip frames) and gen (5x5 generalised coordinates)")
        if self.T is not None:
            if checks.shape_of_safe(self.T) != (5, 4, 4):
                raise ValueError("T must be five 4x4 fingertip frames in the palm frame")
            for i, m in enumerate(self.T):
                checks.finite(f"T[{i}]", m)
                checks.homogeneous(f"T[{i}]", m)
        elif self.gen is not None:  # always, after the first check: exactly one of T and gen
            if checks.shape_of_safe(self.gen) != (5, 5):
                raise ValueError("gen must be a 5x5 matrix: rows X, Y, Z, f1, f2; columns fingers 1..5")
            checks.finite("gen", self.gen)


class SystemFkRequest(Request):
    arm_q: Annotated[list[float], Meta(min_length=6, max_length=6)]
    hand_q: HandJoints
    base: OptionalPose = None

    def __post_init__(self) -> None:
        checks.finite("arm_q", self.arm_q)
        checks.finite("hand_q", self.hand_q)
        _pose_option("base", self.base)


def _check_batch_size(name: str, value: list[Any], item_shape: tuple[int, ...]) -> None:
    if checks.shape_of_safe(value) != item_shape and len(value) > MAX_BATCH:
        raise ValueError(f"{name} has {len(value)} items; at most {MAX_BATCH} per request")


class ArmFkReply(Reply, kw_only=True):
    T: list[Any]
    pose: list[Any]
    flag: int | list[int]


class ArmIkReply(Reply, kw_only=True):
    q: list[Any]


class ArmDurationReply(Reply, kw_only=True):
    seconds: float


class HandFkReply(Reply, kw_only=True):
    T: list[Any]
    gen: list[Any]


class HandIkReply(Reply, kw_only=True):
    below: list[Any]
    above: list[Any]


class SystemFkReply(Reply, kw_only=True):
    palm: list[Any]
    tips: list[Any]
