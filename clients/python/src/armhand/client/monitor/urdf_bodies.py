"""The cell's collision bodies in the URDF's link frames: the safety envelope's capsules.

The envelope (armhand.kinematics.envelope) sees the arm and the hand as capsules between
points of the kinematic chain, with radii from envelope.toml. Here the same capsules are
placed in the link each one moves with, so a planner loading the URDF avoids what the
envelope checks, no more and no less. Where the envelope has no body the URDF still needs
one, these are added and say so by having no `body`:

- the base column (the envelope does not check it: it stands on the table), a capsule of
  the shoulder's radius from the floor up to frame 1;
- a sphere at the origin of link4 and link5 (the wrist centre, inside the wrist capsule),
  and at a finger's link1 when its abduction joint moves (the thumb), so that every link a
  joint moves has a body (a simulator drops a moving link without mass).

Units: mm, in the link frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armhand.client.monitor.spatial import rot_x, trans
from armhand.kinematics import ArmDescription, HandDescription
from armhand.kinematics.envelope import ARM_LINKS, HAND_PARTS

FloatArray = NDArray[np.float64]

__all__ = ["Capsule", "arm_capsules", "hand_capsules"]

_SHOULDER, _UPPER_ARM, _ELBOW, _FOREARM, _WRIST = ARM_LINKS
_PALM, _KNUCKLES, *_FINGER_BODIES = HAND_PARTS


@dataclass(frozen=True)
class Capsule:
    """A segment from `start` to `end` swept by a sphere of `radius` (a sphere when the two
    coincide), fixed in `link`. `body` names the envelope body it stands for (None: added for
    the URDF only); `name` is unique in the model and names its URDF collision elements."""

    link: str
    name: str
    body: str | None
    start: FloatArray
    end: FloatArray
    radius: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def volume(self) -> float:
        r = self.radius
        return math.pi * r * r * self.length + 4.0 / 3.0 * math.pi * r**3


def _capsule(link: str, name: str, body: str | None, start: object, end: object, radius: float) -> Capsule:
    return Capsule(link, name, body, np.array(start, dtype=np.float64), np.array(end, dtype=np.float64), float(radius))


def arm_capsules(desc: ArmDescription, radii: Mapping[str, float]) -> list[Capsule]:
    """The arm's bodies in base_link, link1 .. link6."""
    _require(radii, (*ARM_LINKS,))

    def next_origin(i: int) -> FloatArray:
        """Origin of DH frame i+1 in frame i (i = 1..5)."""
        return (rot_x(desc.dh_alpha[i]) @ trans(x=desc.dh_a[i]) @ trans(z=desc.dh_d[i]))[:3, 3]

    shoulder_height = float(desc.dh_d[0])
    column_radius = radii[_SHOULDER]
    elbow_offset = np.array([desc.dh_a[3], 0.0, 0.0])
    return [
        _capsule("base_link", "base_column", None, [0.0, 0.0, min(column_radius, shoulder_height)],
                 [0.0, 0.0, shoulder_height], column_radius),
        _capsule("link1", "shoulder", _SHOULDER, np.zeros(3), next_origin(1), radii[_SHOULDER]),
        _capsule("link2", "upper_arm", _UPPER_ARM, np.zeros(3), next_origin(2), radii[_UPPER_ARM]),
        _capsule("link3", "elbow", _ELBOW, np.zeros(3), elbow_offset, radii[_ELBOW]),
        _capsule("link3", "forearm", _FOREARM, elbow_offset, next_origin(3), radii[_FOREARM]),
        _capsule("link4", "link4_wrist_centre", None, np.zeros(3), np.zeros(3), radii[_WRIST]),
        _capsule("link5", "link5_wrist_centre", None, np.zeros(3), np.zeros(3), radii[_WRIST]),
        _capsule("link6", "wrist", _WRIST, np.zeros(3), np.asarray(desc.flange)[:3, 3], radii[_WRIST]),
    ]  # fmt: skip


def hand_capsules(desc: HandDescription, radii: Mapping[str, float]) -> list[Capsule]:
    """The hand's bodies in palm and the finger links. The palm capsule reaches back to where
    the flange is (the HANDHUB bracket), with or without the arm, as in the envelope."""
    _require(radii, (*HAND_PARTS,))
    bases = np.asarray(desc.bases)[:, :3, 3]
    flange_in_palm = np.linalg.inv(desc.handhub)[:3, 3]
    capsules = [
        _capsule("palm", "palm", _PALM, flange_in_palm, np.zeros(3), radii[_PALM]),
        _capsule("palm", "knuckles", _KNUCKLES, bases[0], bases[3], radii[_KNUCKLES]),
    ]
    for k, finger in enumerate(desc.finger_names):
        body = _FINGER_BODIES[k]
        radius = radii[body]
        if not desc.lower[0, k] == desc.upper[0, k] == 0.0:
            capsules.append(_capsule(f"{finger}_link1", f"{finger}_abduction", None, np.zeros(3), np.zeros(3), radius))
        for phalanx, length in enumerate(desc.links[k], start=1):
            capsules.append(_capsule(f"{finger}_link{phalanx + 1}", f"{finger}_phalanx{phalanx}", body,
                                     np.zeros(3), [float(length), 0.0, 0.0], radius))
    return capsules


def _require(radii: Mapping[str, float], names: tuple[str, ...]) -> None:
    missing = [name for name in names if name not in radii]
    if missing:
        raise ValueError(f"no capsule radius for {', '.join(missing)}; give one per body: {', '.join(names)}")
    bad = [name for name in names if not (math.isfinite(radii[name]) and radii[name] > 0.0)]
    if bad:
        raise ValueError(f"capsule radii must be positive, got {', '.join(f'{n}={radii[n]!r}' for n in bad)}")
