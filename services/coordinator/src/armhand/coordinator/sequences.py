"""Sequences: from TOML/JSON documents, from Python, and the pick / place template.

    seq = (SequenceBuilder("wave")
           .step(pose="ready", shape="open")
           .step(arm={"op": "mvs", "target": [350, 0, 200, -90, 0, 90]}, shape="power", settle_ms=200)
           .build())
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from armhand.coordinator.cell_config import CellConfig
from armhand.kinematics import matrix_to_xyzabc, xyzabc_to_matrix
from armhand.schemas.coord import Sequence
from armhand.schemas.documents import read_sequence_document

# How far from its place pose a placed object may be seen for the pick to count as done.
PLACED_WITHIN_MM = 10.0


class SequenceError(ValueError):
    pass


def sequence_from_document(document: dict[str, Any]) -> Sequence:
    """Validate a decoded document (the contract's Sequence map) into a Sequence."""
    try:
        return msgspec.convert(document, Sequence)
    except msgspec.ValidationError as error:
        raise SequenceError(f"not a valid sequence: {error}") from None


def load_sequence(path: str | Path) -> Sequence:
    try:
        document = read_sequence_document(path)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as error:
        raise SequenceError(f"{path}: {error}") from None
    return sequence_from_document(document)


class SequenceBuilder:
    def __init__(self, name: str) -> None:
        self.name = name
        self._steps: list[dict[str, Any]] = []

    def step(self, *, name: str | None = None, arm: dict | None = None, hand: dict | None = None,
             pose: str | None = None, shape: str | None = None, vision: dict | None = None,
             sync: bool | None = None, settle_ms: int = 0, check: dict | None = None) -> SequenceBuilder:
        fields = {
            "name": name,
            "arm": arm,
            "hand": hand,
            "pose": pose,
            "shape": shape,
            "vision": vision,
            "sync": sync,
            "settle_ms": settle_ms,
            "check": check,
        }
        self._steps.append({k: v for k, v in fields.items() if v is not None})
        return self

    def build(self) -> Sequence:
        return sequence_from_document({"name": self.name, "steps": self._steps})


def _raised(offset: tuple[float, ...], mm: float) -> list[float]:
    """The grasp offset lifted by `mm` along the object's z (the approach / lift pose)."""
    lift = np.eye(4)
    lift[2, 3] = mm
    return matrix_to_xyzabc(lift @ xyzabc_to_matrix(np.asarray(offset, dtype=float))).tolist()


def _in_world(place: tuple[float, ...], offset: list[float] | tuple[float, ...]) -> list[float]:
    return matrix_to_xyzabc(
        xyzabc_to_matrix(np.asarray(place)) @ xyzabc_to_matrix(np.asarray(offset, dtype=float))
    ).tolist()


def pick_and_place(cell: CellConfig, label: str, *, camera: str | None = None, shape: str | None = None,
                   place: tuple[float, ...] | None = None, name: str | None = None) -> Sequence:
    """Home the hand, approach, grasp (the hand closes while the arm descends, synchronised),
    lift, transfer, place, release, retreat: the object seen by vision, put at `place`; then
    check that vision sees it there, within PLACED_WITHIN_MM.

    The hand is homed first: after power-up its servos have no known position and a timed
    hand move is refused until they have one."""
    shape = shape or cell.pick_shape
    place = place or cell.place
    grasp = cell.grasp_offset(shape)
    above = _raised(grasp, cell.approach_mm)
    builder = SequenceBuilder(name or f"pick-and-place {label}").step(name="home the hand", hand={"op": "home"})
    if cell.tool is not None:
        builder.step(name="tool = palm", arm={"op": "tool", "target": list(cell.tool)})
    seen = {"label": label, **({"camera": camera} if camera else {})}
    return (
        builder.step(name="approach", vision={**seen, "offset": above, "op": "mov"}, shape="open")
        .step(name="grasp", vision={**seen, "offset": list(grasp), "op": "mvs"}, shape=shape, settle_ms=200)
        .step(name="lift", vision={**seen, "offset": above, "op": "mvs"})
        .step(name="transfer", arm={"op": "mov", "target": _in_world(place, above)})
        .step(name="place", arm={"op": "mvs", "target": _in_world(place, grasp)})
        .step(name="release", shape="open", settle_ms=200)
        .step(name="retreat", arm={"op": "mvs", "target": _in_world(place, above)})
        .step(name="check the place", check={**seen, "at": list(place), "within_mm": PLACED_WITHIN_MM})
        .build()
    )
