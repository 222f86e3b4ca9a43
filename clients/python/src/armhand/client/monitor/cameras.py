"""Camera extrinsics (camera pose in the world), so vision objects can be drawn in the world.

From, later ones winning: the coordinator's packaged cell description (`data/cell.toml` of
armhand-coordinator, when installed: the same default the coordinator maps detections
with), the `[cameras.<name>] extrinsics = [x, y, z, a, b, c]` tables of the --config TOML
(the cell file's form), its `[monitor.cameras]` table (`<name> = [x, y, z, a, b, c]`, or a
4x4), and `--camera NAME=X,Y,Z,A,B,C` flags. A coordinator run with another cell file needs
that file as the monitor's --config too."""

from __future__ import annotations

import argparse
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from armhand.kinematics import as_transform


def camera_flag(text: str) -> tuple[str, np.ndarray]:
    """argparse type for NAME=X,Y,Z,A,B,C (a MELFA vector, mm and degrees)."""
    name, _, numbers = text.partition("=")
    try:
        values = [float(v) for v in numbers.split(",")]
        if not name or len(values) != 6:
            raise ValueError
        return name, as_transform(np.array(values))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=X,Y,Z,A,B,C, e.g. cam0=350,0,800,180,0,0") from None


def default_cameras() -> dict[str, np.ndarray]:
    """The cameras of the coordinator's packaged cell description (none without it). Only
    its data file is read, so the monitor does not depend on the coordinator's code."""
    try:
        source = resources.files("armhand.coordinator").joinpath("data", "cell.toml")
        document = tomllib.loads(source.read_text())
    except (ModuleNotFoundError, FileNotFoundError, OSError, tomllib.TOMLDecodeError):
        return {}
    return _cameras(document, "armhand.coordinator/data/cell.toml")


def cameras_from_config(path: Path | None) -> dict[str, np.ndarray]:
    if path is None:
        return {}
    with open(path, "rb") as f:
        document = tomllib.load(f)
    return _cameras(document, str(path))


def _cameras(document: dict[str, Any], path: str) -> dict[str, np.ndarray]:
    cameras: dict[str, np.ndarray] = {}
    for name, spec in (document.get("cameras") or {}).items():
        if isinstance(spec, dict) and "extrinsics" in spec:
            cameras[name] = _pose(spec["extrinsics"], f"{path}: [cameras.{name}] extrinsics")
    for name, spec in ((document.get("monitor") or {}).get("cameras") or {}).items():
        cameras[name] = _pose(spec, f"{path}: [monitor.cameras] {name}")
    return cameras


def _pose(value: Any, where: str) -> np.ndarray:
    try:
        return as_transform(np.array(value, dtype=np.float64))
    except (ValueError, TypeError) as error:
        raise ValueError(f"{where}: {error}") from None
