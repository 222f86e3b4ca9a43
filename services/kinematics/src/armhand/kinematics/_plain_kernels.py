"""The kernel modules as plain Python: the same source files, with numba's decorators
replaced by no-ops, imported under ``armhand.kinematics._plain.<name>``.

Why: a service that loads its compiled kernels in the background after it is alive must
still answer in the meantime without numba (whose import alone is a second of CPU here, and
whose compiler lock a loading thread holds). The kernels are written in scalar Python, so
they run uncompiled, 10-100 times slower, with the same results: one source for both, no
second implementation to keep in step (tests/kinematics/test_plain_kernels.py compares them).

A plain module's relative imports resolve inside ``_plain`` too, so a plain kernel never
calls a compiled one. Packages under ``_plain`` are empty stand-ins (their ``__init__`` is
not run).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import re
import sys
from pathlib import Path
from types import ModuleType

_PACKAGE = __name__.rpartition(".")[0]
PLAIN_PACKAGE = f"{_PACKAGE}._plain"
_SOURCE_ROOT = Path(__file__).parent
_NUMBA_IMPORT = re.compile(r"^from numba import [\w, ]+$", re.MULTILINE)
_STAND_IN = f"from {_PACKAGE}._no_jit import njit, prange"


class _PlainModule(importlib.abc.Loader):
    def __init__(self, source: Path) -> None:
        self.source = source

    def create_module(self, spec):
        return None

    def exec_module(self, module: ModuleType) -> None:
        text = _NUMBA_IMPORT.sub(_STAND_IN, self.source.read_text(encoding="utf-8"))
        if re.search(r"^\s*(import numba|from numba)", text, re.MULTILINE):
            raise ImportError(f"{self.source.name} imports numba in a way the plain copy cannot replace")
        # The real file name, so a traceback points at the line that is also the kernel's.
        exec(compile(text, str(self.source), "exec"), module.__dict__)


class _EmptyPackage(importlib.abc.Loader):
    def create_module(self, spec):
        return None

    def exec_module(self, module: ModuleType) -> None:
        pass


class _PlainFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname != PLAIN_PACKAGE and not fullname.startswith(PLAIN_PACKAGE + "."):
            return None
        parts = fullname[len(PLAIN_PACKAGE) + 1:].split(".") if fullname != PLAIN_PACKAGE else []
        place = _SOURCE_ROOT.joinpath(*parts)
        if place.is_dir():
            spec = importlib.machinery.ModuleSpec(fullname, _EmptyPackage(), is_package=True)
            spec.submodule_search_locations = []
            return spec
        source = place.with_suffix(".py")
        if source.is_file():
            return importlib.machinery.ModuleSpec(fullname, _PlainModule(source), origin=str(source))
        return None


def _install() -> None:
    if not any(isinstance(finder, _PlainFinder) for finder in sys.meta_path):
        sys.meta_path.append(_PlainFinder())


def plain(name: str) -> ModuleType:
    """The uncompiled copy of kernel module ``armhand.kinematics.<name>``."""
    _install()
    return importlib.import_module(f"{PLAIN_PACKAGE}.{name}")
