"""The compiled kernel modules, imported on first use rather than with the package.

Why: ``import numba`` costs 1.3-2.2 s of CPU here, and most processes that import
``armhand.kinematics`` (the client, the monitor, the vision simulator, tools reading a
description) never run a kernel. So no module of the package imports a kernel module (or
numba) at its top; the code that calls a kernel asks for its module here. The first call
pays numba's import and the kernel's cache load (or compile); ``warmup()`` does that ahead
of time, in the parts a process uses.

Concurrent first uses (a service's background warm-up and its first request) are safe:
Python's per-module import lock makes the second thread wait for the first one's import,
and numba's compiler lock serialises loading the same kernel.
"""

from __future__ import annotations

import importlib
import sys
import threading
from types import ModuleType

_PACKAGE = __name__.rpartition(".")[0]
_loaded: dict[str, ModuleType] = {}
_warming: set[int] = set()  # the threads loading kernels in the background (RV2A.fk)


def kernels(name: str) -> ModuleType:
    """The kernel module ``armhand.kinematics.<name>`` (e.g. "_arm_fk_kernels",
    "motion._motion_kernels"), imported on the first call."""
    module = _loaded.get(name)
    if module is None:
        module = importlib.import_module(f"{_PACKAGE}.{name}")
        _loaded[name] = module
    return module


def ready(name: str, kernel: str):
    """The kernel ``kernel`` of module ``name`` if it can run now without loading anything
    (module imported, at least one compiled overload), else None: a caller with a numpy way
    takes that instead of numba's import, or of waiting while a background warm-up holds
    numba's compiler lock (see transforms.xyzabc_to_matrix)."""
    module = sys.modules.get(f"{_PACKAGE}.{name}")
    if module is None or getattr(getattr(module, "__spec__", None), "_initializing", False):
        return None
    dispatcher = getattr(module, kernel, None)
    return dispatcher if dispatcher is not None and dispatcher.overloads else None


def warming() -> bool:
    """Whether another thread is loading kernels in the background now: single-pose FK is
    then answered uncompiled rather than waiting for numba (see RV2A.fk)."""
    return bool(_warming) and (len(_warming) > 1 or threading.get_ident() not in _warming)


def warming_here(active: bool) -> None:
    """Mark this thread as a background warm-up (or no longer one)."""
    (_warming.add if active else _warming.discard)(threading.get_ident())


def entry_point(dispatcher, *examples):
    """The compiled function of a kernel for arguments typed like ``examples`` (loaded from
    the cache, or compiled), called without numba's type dispatch: the caller must pass
    exactly those types (a wrong dtype or layout would be read as raw memory)."""
    from numba import typeof

    signature = tuple(typeof(example) for example in examples)
    dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point
