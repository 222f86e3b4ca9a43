"""What a kernel user's start-up leaves out, and how it loads: a process that loads its
kernels (as the arm server does) imports none of numba's np.random and np.polynomial
implementations and no yaml, and has the collector on again afterwards with the start-up's
objects frozen (pauses nest); processes starting together on an empty cache take the
warm-up parts in an order that lets them compile different parts side by side."""

from __future__ import annotations

import gc
import json
import subprocess
import sys

import pytest

from armhand.kinematics.warm import collector_paused

pytestmark = pytest.mark.timeout(120)

_CHILD = """
import gc, importlib.util, json, sys
from armhand.kinematics import warmup
from armhand.kinematics._kernels import _UNUSED_EXTENSIONS
warmup(batch=False)
from armhand.kinematics import default_rv2a
arm = default_rv2a()
T, _ = arm.fk([0.0, 0.0, 90.0, 0.0, 30.0, 0.0])
print(json.dumps({
    "left_out": [name for name in _UNUSED_EXTENSIONS if getattr(sys.modules.get(name), "__file__", None) is None],
    "yaml_installed": importlib.util.find_spec("yaml") is not None,
    "yaml_imported": "yaml" in sys.modules,
    "collector_on": gc.isenabled(),
    "frozen": gc.get_freeze_count(),
    "fk_x": float(T[0, 3]),
}))
"""


def test_a_kernel_user_loads_only_what_its_kernels_use():
    result = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=100, check=True)
    seen = json.loads(result.stdout.strip().splitlines()[-1])
    from armhand.kinematics._kernels import _UNUSED_EXTENSIONS

    assert seen["left_out"] == list(_UNUSED_EXTENSIONS)
    assert not seen["yaml_imported"] or not seen["yaml_installed"]
    assert seen["collector_on"] and seen["frozen"] > 10_000  # numba's objects, frozen once loaded
    assert seen["fk_x"] > 0  # and the kernels run


def test_collector_pauses_nest_and_restore_its_state():
    was = gc.isenabled()
    try:
        gc.enable()
        with collector_paused():
            assert not gc.isenabled()
            with collector_paused():
                assert not gc.isenabled()
            assert not gc.isenabled()  # the outer load still runs
        assert gc.isenabled()
        gc.disable()
        with collector_paused():
            pass
        assert not gc.isenabled()  # off before: stays off
    finally:
        (gc.enable if was else gc.disable)()


@pytest.mark.parametrize(("held", "expected"), [
    # another process compiles the envelope check: the single-pose kernels and their parts first
    ({"envelope"}, ["single", "fk", "ik", "motion", "waited envelope", "envelope"]),
    # another compiles the single-pose kernels: the envelope check meanwhile, then the rest
    ({"single"}, ["envelope", "waited single", "single", "fk", "ik", "motion"]),
    ({"envelope", "single"}, ["waited single", "single", "fk", "ik", "motion", "waited envelope", "envelope"]),
    (set(), ["envelope", "single", "fk", "ik", "motion"]),
])
def test_processes_starting_together_compile_different_parts(monkeypatch, held, expected):
    """The order of the warm-up parts on an empty cache: a part another process holds is
    left for later, the parts that run the single-pose kernels come after those."""
    import contextlib

    import armhand.kinematics.warm as warm

    done: list[str] = []
    busy = set(held)

    @contextlib.contextmanager
    def first_alone(part, *, wait=True):
        if part in busy and not wait:
            yield False
            return
        if part in busy:  # waits for the other process, then loads what it compiled
            done.append(f"waited {part}")
            busy.discard(part)
        yield True

    monkeypatch.setattr(warm, "first_alone", first_alone)
    monkeypatch.setattr(warm, "_start_numba", lambda: None)
    monkeypatch.setattr(warm, "_run_part", lambda part, arm, q, pose: done.append(part))
    warm._warm(fk=True, ik=True, motion=True, envelope=True, batch=False)
    assert done == expected
