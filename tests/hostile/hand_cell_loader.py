"""tests/hand/hand_cell.py, importable from tests/hostile."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_spec = importlib.util.spec_from_file_location("hand_cell", Path(__file__).resolve().parents[1] / "hand" / "hand_cell.py")
_module = sys.modules.setdefault("hand_cell", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(_module)
hand_cell = _module.hand_cell
hand_cell_prefix = _module.PREFIX
