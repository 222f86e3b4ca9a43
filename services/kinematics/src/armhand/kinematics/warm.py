"""Loading (on an empty cache: compiling) the kernels ahead of their first use, by parts,
now or in a background thread (see armhand.kinematics._kernels for why they load lazily)."""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time

import numpy as np

from ._compile_locks import first_alone
from ._kernels import import_numba, warming_here
from .arm import RV2A, default_rv2a
from .motion import plan_mov, plan_mvs, track_joints
from .rotations import matrix_to_quaternion, quaternion_to_matrix, slerp
from .transforms import matrix_to_xyzabc, xyzabc_to_matrix

_log = logging.getLogger("armhand.kinematics")


def warmup(*, fk: bool = True, ik: bool = True, motion: bool = True, envelope: bool = True,
           batch: bool = True) -> None:
    """Load (on a cold cache: compile) the compiled kernels of the parts named, now rather than
    on first use. With no arguments: every kernel (what an installation's cache is seeded with).

    ``fk`` / ``ik``: single poses and short (serial) batches, IK's choice of a solution and
    MELFA vectors; ``motion``: the motion model's profile, line and quaternion kernels, the
    posture keeping of MVS/arc paths; ``envelope``: the safety envelope's check; ``batch``: the
    parallel kernels for batches of 256 and more (and numba's thread pool), the slow ones to
    compile, which only the kinematics service needs at start (elsewhere they load on the
    first big batch). A process calls this at start-up, before it serves, with the
    parts it uses, so its first request is not the slow one (or ``load_in_background``).
    While it runs, the process's other threads get the kernels' plain copies.
    """
    started = time.process_time()
    warming_here(True)  # this thread loads the compiled kernels; other threads run plain meanwhile
    try:
        _warm(fk=fk, ik=ik, motion=motion, envelope=envelope, batch=batch)
    finally:
        warming_here(False)
    # Process CPU (every thread's) while this ran: what `armhand bench start` reads next to it.
    parts_loaded = [part for part, wanted in zip(_PART_NAMES, (fk, ik, motion, envelope, batch), strict=True) if wanted]
    _log.info("kernels loaded", extra={"fields": {"parts": ",".join(parts_loaded),
                                                  "cpu_s": round(time.process_time() - started, 3)}})


def _warm(*, fk: bool, ik: bool, motion: bool, envelope: bool, batch: bool) -> None:
    _start_numba()
    arm = default_rv2a()
    q = np.array([0.0, 0.0, 90.0, 0.0, 30.0, 0.0])
    with first_alone("single"):
        arm.load_kernels()  # the single-pose entry points (FK and both IK forms)
    T, _ = arm.fk(q)
    parts = {"fk": fk, "ik": ik, "motion": motion, "envelope": envelope, "batch": batch}
    parts_loaded = [part for part, wanted in parts.items() if wanted]
    later = []
    for part in parts_loaded:  # the parts nobody else is compiling now, then the others
        with first_alone(part, wait=False) as mine:
            if mine:
                _PARTS[part](arm, T, q)
            else:
                later.append(part)
    for part in later:
        with first_alone(part):
            _PARTS[part](arm, T, q)


_PART_NAMES = ("fk", "ik", "motion", "envelope", "batch")
_requested: set[str] = set()
_loaders: list[threading.Thread] = []
_loaders_lock = threading.Lock()


def load_in_background(**parts: bool) -> threading.Thread | None:
    """Start loading the kernels of ``parts`` (as for ``warmup``: every part unless told
    otherwise) in a thread, and return at once: a service calls this, then declares itself
    alive. Until the thread is done, every other thread runs the kernels' plain copies (see
    _kernels), so the first requests are answered at once, only slower (milliseconds rather
    than microseconds); then the compiled ones. Nothing waits on numba's import or compiler
    lock meanwhile. Returns the thread, or None when those parts are loading or loaded
    already (two services in one process ask for their parts each).

    The thread runs at a lower CPU priority (nice +10, that thread and the batch worker pool
    it starts): on a machine where a whole cell starts at once, the device servers' work (a
    synchronised start's deadline) comes before bulk kinematics.

    Only the kinematics service loads this way: its single-pose answers stay near a Zenoh
    echo uncompiled. A move's envelope check or an MVS path does not (~100 ms against its 2
    ms goal), so the arm server, the coordinator and the CR1 simulator call ``warmup``
    before they are alive."""
    wanted = {name for name in _PART_NAMES if parts.get(name, True)}
    with _loaders_lock:
        missing = wanted - _requested
        if not missing:
            return None
        _requested.update(missing)
        chosen = {name: name in missing for name in _PART_NAMES}
        loader = threading.Thread(target=_load, kwargs=chosen, name="kernel-load", daemon=True)
        warming_here(True, loader)
        _loaders.append(loader)
    loader.start()
    return loader


def wait_for_kernels(timeout: float | None = None) -> bool:
    """Wait until every background loading started so far is done (True), or until
    ``timeout`` s passed (False)."""
    deadline = None if timeout is None else time.monotonic() + timeout
    for loader in list(_loaders):
        loader.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
        if loader.is_alive():
            return False
    return True


def _load(**parts: bool) -> None:
    with contextlib.suppress(OSError):  # not allowed here: the process's own priority then
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
    try:
        warmup(**parts)
    except Exception:  # the plain copies keep serving; a compiled kernel then loads on first use
        _log.exception("loading the kernels in the background failed")
    finally:
        warming_here(False, threading.current_thread())


def _start_numba() -> None:
    """numba's import and the set-up of its code generator (its first cache load does that,
    ~0.7 s): outside the compile locks, so that processes on a warm cache do it side by side."""
    import_numba()
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    except Exception:  # an internal of numba's: if it moves, the first part's lock pays instead
        _log.debug("numba set-up ahead of the kernels failed", exc_info=True)


def _warm_fk(arm: RV2A, T, q) -> None:
    arm.fk(np.tile(q, (2, 1)))  # serial batch
    xyzabc_to_matrix(matrix_to_xyzabc(T))


def _warm_ik(arm: RV2A, T, q) -> None:
    arm.ik(np.stack([T] * 2))
    arm.ik(np.stack([matrix_to_xyzabc(T)] * 2))
    arm.ik_best(T, q)  # the choice of one solution (its IK is the single-pose one: loaded)
    arm.ik_best(np.stack([T] * 2), q)


def _warm_envelope(arm: RV2A, T, q) -> None:
    from .envelope import Envelope

    Envelope.from_file().warm()


def _warm_batch(arm: RV2A, T, q) -> None:
    arm.fk(np.tile(q, (300, 1)))
    arm.ik(np.stack([T] * 300))
    arm.ik(np.stack([matrix_to_xyzabc(T)] * 300))


def _warm_motion(arm: RV2A, T, q) -> None:
    # The quaternion kernels, through the path check every MVS and arc gets.
    T_end = T.copy()
    T_end[0, 3] += 10.0
    motion = plan_mvs(T, T_end, robot=arm)
    motion.sample(np.linspace(0.0, motion.duration, 3))
    track_joints(motion, np.linspace(0.0, motion.duration, 3), q, robot=arm)
    plan_mov(q, q + 10.0, robot=arm).sample(np.linspace(0.0, 1.0, 3))
    keys = matrix_to_quaternion(np.stack([T, T_end]))
    quaternion_to_matrix(slerp(keys[0], keys[1], np.linspace(0.0, 1.0, 3)))  # the arcs' orientation


_PARTS = {"fk": _warm_fk, "ik": _warm_ik, "motion": _warm_motion, "envelope": _warm_envelope,
          "batch": _warm_batch}
