"""Vision publications: P/vision/<camera>/objects, from a vision client."""

from __future__ import annotations

from typing import Annotated

import msgspec
from msgspec import Meta

from armhand.schemas import checks
from armhand.schemas.common import Message


class VisionObject(msgspec.Struct, kw_only=True):
    id: str
    label: str
    score: Annotated[float, Meta(ge=0, le=1)] = 1.0
    pose: list[float | list[float]]
    """Object pose in the camera frame: MELFA vector [x,y,z,a,b,c] (mm, deg) or 4x4."""

    def __post_init__(self) -> None:
        checks.pose("pose", self.pose)


class VisionObjects(Message, kw_only=True):
    camera: str
    image_t: float
    """UNIX time (s) the image was taken; detections are aged from this, not from t."""
    objects: Annotated[list[VisionObject], Meta(max_length=1000)] = msgspec.field(default_factory=list)
