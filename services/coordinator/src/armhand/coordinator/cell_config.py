"""The cell description (data/cell.toml): named poses and shapes, grasp offsets, cameras."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from armhand.kinematics import Talos, matrix_to_xyzabc, xyzabc_to_matrix


class CellConfigError(ValueError):
    pass


@dataclass(frozen=True)
class NamedPose:
    name: str
    q: tuple[float, ...] | None = None
    target: tuple[float, ...] | None = None
    flag: int | None = None

    def command(self) -> dict[str, Any]:
        """The arm command that goes to this pose."""
        if self.q is not None:
            return {"op": "mvj", "target": list(self.q)}
        command: dict[str, Any] = {"op": "mov", "target": list(self.target)}
        if self.flag is not None:
            command["flag"] = self.flag
        return command


@dataclass(frozen=True)
class CellConfig:
    tool: tuple[float, ...] | None
    poses: dict[str, NamedPose]
    shapes: dict[str, list[list[float]]]
    grasp_offsets: dict[str, tuple[float, ...]]
    cameras: dict[str, np.ndarray]
    approach_mm: float
    pick_shape: str
    place: tuple[float, ...]
    max_age_s: float
    source: str

    def pose(self, name: str) -> NamedPose:
        if name not in self.poses:
            raise CellConfigError(f"no pose {name!r}; known poses: {', '.join(sorted(self.poses))}")
        return self.poses[name]

    def shape(self, name: str) -> list[list[float]]:
        if name not in self.shapes:
            raise CellConfigError(f"no hand shape {name!r}; known shapes: {', '.join(sorted(self.shapes))}")
        return self.shapes[name]

    def grasp_offset(self, shape: str) -> tuple[float, ...]:
        if shape not in self.grasp_offsets:
            raise CellConfigError(
                f"no grasp offset for shape {shape!r}; known: {', '.join(sorted(self.grasp_offsets))}"
            )
        return self.grasp_offsets[shape]

    def camera(self, name: str) -> np.ndarray:
        if name not in self.cameras:
            raise CellConfigError(
                f"no camera {name!r} in {self.source}; known cameras: {', '.join(sorted(self.cameras)) or 'none'}"
            )
        return self.cameras[name]


def _vector(value: Any, where: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n or not all(isinstance(v, int | float) for v in value):
        raise CellConfigError(f"{where}: expected {n} numbers, got {value!r}")
    return tuple(float(v) for v in value)


def load_cell_config(path: str | Path | None = None) -> CellConfig:
    if path is None:
        text = resources.files("armhand.coordinator").joinpath("data/cell.toml").read_text()
        source = "the packaged cell.toml"
    else:
        text = Path(path).read_text()
        source = str(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CellConfigError(f"{source}: {error}") from None
    tool_spec = doc.get("arm", {}).get("tool", "handhub")
    if tool_spec == "handhub":
        tool = tuple(float(v) for v in _handhub_vector())
    elif tool_spec in (None, "none", "flange"):
        tool = None
    else:
        tool = _vector(tool_spec, "[arm] tool", 6)
    poses = {}
    for name, spec in doc.get("poses", {}).items():
        if "q" in spec:
            poses[name] = NamedPose(name, q=_vector(spec["q"], f"[poses] {name}.q", 6))
        elif "target" in spec:
            poses[name] = NamedPose(
                name, target=_vector(spec["target"], f"[poses] {name}.target", 6), flag=spec.get("flag")
            )
        else:
            raise CellConfigError(f"{source}: pose {name!r} needs q (joints) or target (MELFA vector)")
    hand = Talos()
    shapes = {}
    for name, matrix in doc.get("shapes", {}).items():
        array = np.asarray(matrix, dtype=float)
        if array.shape != (4, 5):
            raise CellConfigError(f"{source}: shape {name!r} must be 4x5 (rows q1..q4, columns fingers 1..5)")
        problems = hand.limit_violations(array)
        if problems:
            raise CellConfigError(f"{source}: shape {name!r}: " + "; ".join(problems))
        shapes[name] = array.tolist()
    offsets = {name: _vector(v, f"[grasp_offsets] {name}", 6) for name, v in doc.get("grasp_offsets", {}).items()}
    cameras = {name: xyzabc_to_matrix(np.array(_vector(spec.get("extrinsics"), f"[cameras.{name}] extrinsics", 6)))
               for name, spec in doc.get("cameras", {}).items()}  # fmt: skip
    pick = doc.get("pick", {})
    return CellConfig(
        tool=tool, poses=poses, shapes=shapes, grasp_offsets=offsets, cameras=cameras,
        approach_mm=float(pick.get("approach_mm", 100.0)), pick_shape=str(pick.get("shape", "power")),
        place=_vector(pick.get("place", [300.0, 150.0, 30.0, 0.0, 0.0, 0.0]), "[pick] place", 6),
        max_age_s=float(doc.get("vision", {}).get("max_age_s", 1.0)), source=source,
    )  # fmt: skip


def _handhub_vector() -> list[float]:
    return matrix_to_xyzabc(Talos().handhub).tolist()

