"""Import a helper module that lives in another test folder (tests/arm/arm_cell.py, ...).

Each test folder's helpers are imported by bare name from their own folder; a suite in
another folder (hostile input, faults) loads the same module object through here, so a
harness exists once."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

_TESTS = Path(__file__).resolve().parent


def sibling_module(folder: str, name: str) -> ModuleType:
    """tests/<folder>/<name>.py as module `name` (shared with that folder's own tests)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, _TESTS / folder / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
