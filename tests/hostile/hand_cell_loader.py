"""tests/hand/hand_cell.py, importable from tests/hostile."""

from __future__ import annotations

from sibling_modules import sibling_module

_module = sibling_module("hand", "hand_cell")
hand_cell = _module.hand_cell
hand_cell_prefix = _module.PREFIX
