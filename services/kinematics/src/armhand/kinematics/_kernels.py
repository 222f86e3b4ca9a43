"""The compiled kernel modules, imported on first use rather than with the package.

Why: ``import numba`` costs 1.3-2.2 s of CPU here, and most processes that import
``armhand.kinematics`` (the client, the monitor, the vision simulator, tools reading a
description) never run a kernel. So no module of the package imports a kernel module (or
numba) at its top; the code that calls a kernel asks for its module here. The first call
pays numba's import and the kernel's cache load (or compile); ``warmup()`` does that ahead
of time, in the parts a process uses.

While another thread loads kernels in the background (a service that is already alive:
``warm.load_in_background``), every other thread gets the plain copy of a kernel module
(_plain_kernels: the same source, uncompiled) instead of waiting for numba's import or its
compiler lock; once the loading thread is done, the compiled ones.
"""

from __future__ import annotations

import importlib
import sys
import threading
from types import ModuleType

from ._plain_kernels import plain

_PACKAGE = __name__.rpartition(".")[0]
_loaded: dict[str, ModuleType] = {}
_numba_import_lock = threading.Lock()
_warming_lock = threading.Lock()
_warming: dict[int, int] = {}  # id() of the threads loading kernels -> how many loads each runs


def kernels(name: str) -> ModuleType:
    """The kernel module ``armhand.kinematics.<name>`` (e.g. "_arm_fk_kernels",
    "motion._motion_kernels"), imported on the first call; its plain copy while another
    thread loads kernels."""
    if _warming and warming():
        return plain(name)
    module = _loaded.get(name)
    if module is None:
        import_numba()
        module = importlib.import_module(f"{_PACKAGE}.{name}")
        _loaded[name] = module
    return module


# Optional imports of numba's that our kernels never need, hidden while numba loads (see
# import_numba): scipy (its BLAS, for np.dot and friends in kernels) and yaml (to read a
# `.numba_config.yaml` in the working directory; numba's settings come from NUMBA_*
# variables here, as in the systemd units).
_HIDDEN_WHILE_NUMBA_LOADS = ("scipy", "yaml")


def import_numba() -> None:
    """Import numba without letting it import scipy or yaml, where they are installed but
    not loaded.

    numba probes scipy's BLAS when it loads (numba.np.arraymath), to offer np.dot and
    friends in kernels: half a second of CPU here, for an import our kernels never use (they
    are scalar code); its settings module imports yaml for an optional config file (~20 ms).
    A lab installation has neither; a development environment does (the peer libraries of
    the benchmarks and the ROS tools bring them), and this keeps the two alike. A module
    this process imported already stays (and numba uses it, as it would have)."""
    if "numba" in sys.modules:
        return
    with _numba_import_lock:
        if "numba" in sys.modules:
            return
        hidden = [name for name in _HIDDEN_WHILE_NUMBA_LOADS if name not in sys.modules]
        for name in hidden:
            sys.modules[name] = None  # type: ignore[assignment]  # `import <name>` raises ImportError
        try:
            importlib.import_module("numba")
            importlib.import_module("numba.np.arraymath")
        finally:
            for name in hidden:
                if sys.modules.get(name, 0) is None:
                    del sys.modules[name]
        _leave_out_unused_extensions()


# numba's implementations of np.random and np.polynomial: numba imports them and registers
# every function they implement the first time it loads or compiles any kernel (its
# target's `refresh`): ~0.06 CPU s at each kernel user's start. No kernel of ours calls them
# (scalar math on plain arrays), so a process that imports numba through here gets empty
# modules under those names: numba then registers nothing for them. A kernel that did call
# one would fail to compile with numba's typing error (an unknown function), at once and in
# every test run (the suite compiles every kernel at its start), never silently. A module
# some other code imported before numba is left as it is. (Its typed containers cannot be
# left out that way: numba's typing of any class constant imports numba.typed.Dict.)
_UNUSED_EXTENSIONS = (
    "numba.np.random", "numba.np.random.generator_core", "numba.np.random.generator_methods",
    "numba.np.random.legacy",
    "numba.np.polynomial", "numba.np.polynomial.polynomial_core", "numba.np.polynomial.polynomial_functions",
)


def _leave_out_unused_extensions() -> None:
    for name in _UNUSED_EXTENSIONS:
        if name not in sys.modules:
            sys.modules[name] = ModuleType(name, "left out: no armhand kernel uses it (armhand.kinematics._kernels)")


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
    """Whether another thread is loading kernels now and this one is not: this thread then
    runs them uncompiled rather than waiting for numba. A loading thread gets the compiled
    ones (two may load side by side: the services of one process)."""
    return bool(_warming) and id(threading.current_thread()) not in _warming


def warming_here(active: bool, thread: threading.Thread | None = None) -> None:
    """Mark this thread (or ``thread``, before it starts) as a background warm-up, or no
    longer one."""
    key = id(thread) if thread is not None else id(threading.current_thread())
    with _warming_lock:  # nested marks (warmup inside a background loader) are counted
        count = _warming.get(key, 0) + (1 if active else -1)
        if count > 0:
            _warming[key] = count
        else:
            _warming.pop(key, None)


def entry_point(dispatcher, *examples):
    """The compiled function of a kernel for arguments typed like ``examples`` (loaded from
    the cache, or compiled), called without numba's type dispatch: the caller must pass
    exactly those types (a wrong dtype or layout would be read as raw memory)."""
    from numba import typeof

    signature = tuple(typeof(example) for example in examples)
    dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point
