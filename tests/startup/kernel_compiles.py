"""Watching numba from a test: every kernel compile (numba's "numba:compile" event) and every
overload a kernel dispatcher holds, so a test can say "nothing was compiled or loaded while
the server answered"."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator


def kernel_overloads() -> dict[str, int]:
    """Compiled overloads of every kernel dispatcher loaded in this process, by name."""
    from numba.core.registry import CPUDispatcher

    counts = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith("armhand.kinematics") or module is None:
            continue
        for attribute, value in vars(module).items():
            if isinstance(value, CPUDispatcher):
                counts[f"{name}.{attribute}"] = len(value.overloads)
    return counts


@contextlib.contextmanager
def compiles_recorded() -> Iterator[list[str]]:
    """The names of the functions numba compiles inside the block (cache loads are not
    compiles; `kernel_overloads` before and after shows those)."""
    from numba.core import event

    compiled: list[str] = []

    class Recorder(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            compiled.append(str(ev.data["dispatcher"].py_func.__qualname__))

        def on_end(self, ev: event.Event) -> None:
            pass

    recorder = Recorder()
    event.register("numba:compile", recorder)
    try:
        yield compiled
    finally:
        event.unregister("numba:compile", recorder)
