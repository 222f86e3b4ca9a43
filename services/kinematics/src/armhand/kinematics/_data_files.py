"""Reading robot-description TOML files into read-only numpy arrays.

The only I/O of the kinematics package: descriptions are read once, when an object is built.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from os import PathLike
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .transforms import as_transform


def read_toml(path: str | PathLike[str] | None, default_name: str) -> tuple[dict[str, Any], str]:
    """The parsed document and a label saying where it came from.

    ``path=None`` reads ``default_name`` from this package's ``data/`` folder.
    """
    if path is None:
        source = resources.files(__package__).joinpath("data", default_name)
        with source.open("rb") as f:
            return tomllib.load(f), f"armhand.kinematics/data/{default_name}"
    with open(path, "rb") as f:
        return tomllib.load(f), str(path)


def frozen_array(values: Any, shape: tuple[int, ...], what: str) -> NDArray[np.float64]:
    """A float64 array of exactly ``shape``, with its write flag cleared."""
    arr = np.array(values, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: contains NaN or infinity")
    arr.setflags(write=False)
    return arr


def frozen_transform(value: Any, what: str) -> NDArray[np.float64]:
    """A MELFA vector or 4x4 matrix from a file -> read-only 4x4 float64."""
    T = np.array(as_transform(value, what=what), dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"{what}: expected one pose, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError(f"{what}: the rotation part is not a proper rotation matrix")
    T.setflags(write=False)
    return T


def require(table: dict[str, Any], key: str, where: str) -> Any:
    if key not in table:
        raise ValueError(f"{where}: missing key {key!r}")
    return table[key]
