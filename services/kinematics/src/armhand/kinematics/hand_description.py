"""The hand's description as immutable data, loaded from a TOML file (default ``data/talos.toml``)."""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np
from numpy.typing import NDArray

from ._data_files import frozen_array, frozen_transform, read_toml, require

# The closed-form finger IK (abduction q1, then q2..q4 as a planar three-link chain) is for
# exactly this finger structure.
_REQUIRED_ALPHA = (0.0, 90.0, 0.0, 0.0, 0.0)
_REQUIRED_D = (0.0, 0.0, 0.0, 0.0, 0.0)
N_FINGERS = 5


@dataclass(frozen=True)
class HandDescription:
    """Five fingers' link lengths, limits and base frames, and the HANDHUB (mm, degrees).

    Arrays are read-only; finger k is column k of the 4x5 joint matrix:
    ``links`` (5, 3) = [L1, L2, L3] per finger, ``lower``/``upper`` (4, 5) joint limits laid
    out like the joint matrix, ``bases`` (5, 4, 4) = p_0j, ``handhub`` (4, 4) = F_p.
    """

    name: str
    source: str
    finger_names: tuple[str, ...]
    links: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    bases: NDArray[np.float64]
    handhub: NDArray[np.float64]

    @classmethod
    def from_file(cls, path: str | PathLike[str] | None = None) -> HandDescription:
        doc, source = read_toml(path, "talos.toml")
        dh = require(doc, "finger_dh", source)
        alpha = frozen_array(require(dh, "alpha", source), (5,), "finger_dh.alpha")
        d = frozen_array(require(dh, "d", source), (5,), "finger_dh.d")
        if not np.allclose(alpha, _REQUIRED_ALPHA) or not np.allclose(d, _REQUIRED_D):
            raise ValueError(f"{source}: finger_dh must be alpha={list(_REQUIRED_ALPHA)}, d=0 for the closed-form IK")
        fingers = require(doc, "finger", source)
        if len(fingers) != N_FINGERS:
            raise ValueError(f"{source}: expected {N_FINGERS} [[finger]] tables, got {len(fingers)}")
        names, links, lower, upper, bases = [], [], [], [], []
        for k, finger in enumerate(fingers):
            where = f"finger {k + 1}"
            names.append(str(finger.get("name", f"finger{k + 1}")))
            links.append(frozen_array(require(finger, "links", where), (3,), f"{where}.links"))
            lower.append(frozen_array(require(finger, "lower", where), (4,), f"{where}.lower"))
            upper.append(frozen_array(require(finger, "upper", where), (4,), f"{where}.upper"))
            bases.append(frozen_transform(require(finger, "base", where), f"{where}.base"))
        handhub = require(doc, "handhub", source)
        desc = cls(
            name=str(doc.get("name", "hand")),
            source=source,
            finger_names=tuple(names),
            links=frozen_array(links, (5, 3), "links"),
            lower=frozen_array(np.array(lower).T, (4, 5), "lower"),
            upper=frozen_array(np.array(upper).T, (4, 5), "upper"),
            bases=frozen_array(bases, (5, 4, 4), "bases"),
            handhub=frozen_transform(require(handhub, "pose", source), "handhub.pose"),
        )
        if np.any(desc.links <= 0.0):
            raise ValueError(f"{source}: link lengths must be positive")
        if np.any(desc.lower > desc.upper):
            raise ValueError(f"{source}: a finger joint's lower limit is above its upper limit")
        return desc
