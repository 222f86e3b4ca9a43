"""Vision publications from a vision client: P/vision/<camera>/objects (detections) and,
optionally, P/vision/<camera>/image (the picture, for the monitor; an extension)."""

from __future__ import annotations

from typing import Annotated, Literal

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


MediaType = Literal["image/jpeg", "image/png"]


class VisionImage(Message, kw_only=True):
    """P/vision/<camera>/image (extension): one encoded camera picture. The monitor also takes
    a bare JPEG or PNG file as the payload (then the arrival time stands for `image_t`)."""

    camera: str
    image_t: float
    """UNIX time (s) the image was taken: the same clock as VisionObjects.image_t."""
    data: bytes
    """The encoded picture (JPEG or PNG file bytes)."""
    media_type: MediaType | None = None
    """None: told from the data's first bytes."""
