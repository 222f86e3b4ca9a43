"""The arm's description as immutable data, loaded from a TOML file (default ``data/rv2a.toml``)."""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np
from numpy.typing import NDArray

from ._data_files import frozen_array, frozen_transform, read_toml, require

# The closed-form IK is for this structure only: the RV-2A's twist angles, and zero
# link lengths / offsets where the decoupled (spherical-wrist) solution needs them.
_REQUIRED_ALPHA = (0.0, -90.0, 0.0, -90.0, 90.0, -90.0)
_ZERO_A = (0, 4, 5)  # a_0, a_4, a_5 (index = frame i - 1)
_ZERO_D = (1, 2, 4, 5)  # d_2, d_3, d_5, d_6


@dataclass(frozen=True)
class ArmDescription:
    """DH table, joint data and fixed frames of a 6-joint arm (mm, degrees).

    Arrays are read-only. ``dh_a[i]`` is a_{i} of the table row of frame i+1, i.e. the
    modified-DH a_{i-1} of frame i; likewise ``dh_alpha``. ``flange`` is {6}g{F};
    ``tool`` (F_T) and ``base`` (W_0) are the defaults used when a call gives none.
    """

    name: str
    source: str
    dh_alpha: NDArray[np.float64]
    dh_a: NDArray[np.float64]
    dh_d: NDArray[np.float64]
    theta_offset: NDArray[np.float64]
    joint_names: tuple[str, ...]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    max_speed: NDArray[np.float64]
    flange: NDArray[np.float64]
    tool: NDArray[np.float64]
    base: NDArray[np.float64]
    max_spd: float

    @classmethod
    def from_file(cls, path: str | PathLike[str] | None = None) -> ArmDescription:
        doc, source = read_toml(path, "rv2a.toml")
        dh = require(doc, "dh", source)
        joints = require(doc, "joints", source)
        frames = require(doc, "frames", source)
        desc = cls(
            name=str(doc.get("name", "arm")),
            source=source,
            dh_alpha=frozen_array(require(dh, "alpha", source), (6,), "dh.alpha"),
            dh_a=frozen_array(require(dh, "a", source), (6,), "dh.a"),
            dh_d=frozen_array(require(dh, "d", source), (6,), "dh.d"),
            theta_offset=frozen_array(require(dh, "theta_offset", source), (6,), "dh.theta_offset"),
            joint_names=tuple(str(n) for n in joints.get("names", [f"J{i}" for i in range(1, 7)])),
            lower=frozen_array(require(joints, "lower", source), (6,), "joints.lower"),
            upper=frozen_array(require(joints, "upper", source), (6,), "joints.upper"),
            max_speed=frozen_array(require(joints, "max_speed", source), (6,), "joints.max_speed"),
            flange=frozen_transform(frames.get("flange", [0.0] * 6), "frames.flange"),
            tool=frozen_transform(frames.get("tool", [0.0] * 6), "frames.tool"),
            base=frozen_transform(frames.get("base", [0.0] * 6), "frames.base"),
            max_spd=float(require(doc, "max_spd", source)),
        )
        desc.validate()
        return desc

    def validate(self) -> None:
        """Raise ValueError if the data cannot be used by the closed-form kinematics."""
        where = self.source
        if not np.allclose(self.dh_alpha, _REQUIRED_ALPHA):
            raise ValueError(f"{where}: dh.alpha must be {list(_REQUIRED_ALPHA)} for the closed-form IK")
        if np.any(self.dh_a[list(_ZERO_A)] != 0.0) or np.any(self.dh_d[list(_ZERO_D)] != 0.0):
            raise ValueError(f"{where}: the wrist is not spherical (a_0, a_4, a_5, d_2, d_3, d_5, d_6 must be 0)")
        if self.dh_a[2] <= 0.0:
            raise ValueError(f"{where}: the upper-arm length a_2 must be positive")
        if len(self.joint_names) != 6:
            raise ValueError(f"{where}: joints.names needs 6 names")
        if np.any(self.lower > self.upper):
            raise ValueError(f"{where}: a joint's lower limit is above its upper limit")
        if np.any(self.max_speed <= 0.0) or self.max_spd <= 0.0:
            raise ValueError(f"{where}: speeds must be positive")
