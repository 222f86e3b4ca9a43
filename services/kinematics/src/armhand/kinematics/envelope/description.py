"""Reading a cell's safety envelope from TOML (default ``data/envelope.toml``)."""

from __future__ import annotations

from os import PathLike
from typing import Any

import numpy as np

from .._data_files import read_toml, require
from ..arm_description import ArmDescription
from ..hand_description import HandDescription
from .bodies import ARM_LINKS, HAND_PARTS, BodyModel
from .check import Envelope
from .volumes import Box, Cylinder, HalfSpace, Volume, Workspace

__all__ = ["read_envelope"]

_SHAPES = ("half_space", "box", "cylinder")


def read_envelope(path: str | PathLike[str] | None = None, *, arm: ArmDescription | None = None,
                  hand: HandDescription | None = None) -> Envelope:
    doc, source = read_toml(path, "envelope.toml")
    keep_out = tuple(_volume(entry, f"{source}: keep_out[{i}]") for i, entry in enumerate(doc.get("keep_out", [])))
    names = [v.name for v in keep_out]
    if len(set(names)) != len(names):
        raise ValueError(f"{source}: keep_out names must differ, got {names}")
    workspace = None
    if "workspace" in doc:
        table = doc["workspace"]
        lo, hi = (_vector(require(table, key, source), 3, f"{source}: workspace.{key}") for key in ("lo", "hi"))
        if np.any(lo >= hi):
            raise ValueError(f"{source}: workspace.lo must be below workspace.hi on every axis")
        workspace = Workspace(lo, hi)
    radii_table = require(doc, "radii", source)
    unknown = sorted(set(radii_table) - set(ARM_LINKS) - set(HAND_PARTS))
    if unknown:
        known = ", ".join((*ARM_LINKS, *HAND_PARTS))
        raise ValueError(f"{source}: radii: unknown bodies {unknown}; the bodies are {known}")
    radii = {}
    for name in (*ARM_LINKS, *HAND_PARTS):
        value = _number(require(radii_table, name, f"{source}: radii"), f"{source}: radii.{name}")
        if value <= 0.0:
            raise ValueError(f"{source}: radii.{name} must be positive, got {value:g}")
        radii[name] = value
    margin = _number(doc.get("margin_mm", 0.0), f"{source}: margin_mm")
    if margin < 0.0:
        raise ValueError(f"{source}: margin_mm must not be negative, got {margin:g}")
    bodies = BodyModel(arm or ArmDescription.from_file(), hand or HandDescription.from_file(), radii)
    return Envelope(keep_out, workspace, bodies, margin, source)


def _volume(entry: Any, where: str) -> Volume:
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: expected a table with name and one of {', '.join(_SHAPES)}")
    name = str(require(entry, "name", where))
    shapes = [s for s in _SHAPES if s in entry]
    if len(shapes) != 1:
        raise ValueError(f"{where} ({name}): give exactly one of {', '.join(_SHAPES)}")
    shape, spec = shapes[0], entry[shapes[0]]
    where = f"{where} ({name}).{shape}"
    if shape == "half_space":
        normal = _vector(require(spec, "normal", where), 3, f"{where}.normal")
        length = float(np.linalg.norm(normal))
        if length == 0.0:
            raise ValueError(f"{where}.normal must not be zero")
        return HalfSpace(name, normal / length, _number(require(spec, "offset", where), f"{where}.offset") / length)
    if shape == "box":
        lo, hi = (_vector(require(spec, key, where), 3, f"{where}.{key}") for key in ("lo", "hi"))
        if np.any(lo >= hi):
            raise ValueError(f"{where}: lo must be below hi on every axis")
        return Box(name, lo, hi)
    center = _vector(require(spec, "center", where), 2, f"{where}.center")
    radius = _number(require(spec, "radius", where), f"{where}.radius")
    z_lo, z_hi = _vector(require(spec, "z", where), 2, f"{where}.z")
    if radius <= 0.0 or z_lo >= z_hi:
        raise ValueError(f"{where}: radius must be positive and z = [low, high] with low < high")
    return Cylinder(name, center, radius, float(z_lo), float(z_hi))


def _vector(value: Any, size: int, what: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected {size} numbers, got {value!r}") from None
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{what}: expected {size} finite numbers, got {value!r}")
    return array


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ValueError(f"{what}: expected a finite number, got {value!r}")
    return float(value)
