"""Loading (on an empty cache: compiling) the kernels ahead of their first use, by parts,
now or in a background thread (see armhand.kinematics._kernels for why they load lazily)."""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import threading
import time
from collections.abc import Awaitable, Iterator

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
        with collector_paused():
            _warm(fk=fk, ik=ik, motion=motion, envelope=envelope, batch=batch)
    finally:
        warming_here(False)
    # Process CPU (every thread's) while this ran: what `armhand bench start` reads next to it.
    parts_loaded = [part for part, wanted in zip(_PART_NAMES, (fk, ik, motion, envelope, batch), strict=True) if wanted]
    _log.info("kernels loaded", extra={"fields": {"parts": ",".join(parts_loaded),
                                                  "cpu_s": round(time.process_time() - started, 3)}})


_collector_lock = threading.Lock()
_collector_pauses = [0, False]  # loads running now; whether the collector was on before the first


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off while kernels load, and what exists then
    frozen once the last load ends (gc.freeze: later collections do not walk it again).

    Why: numba's import and the kernels' loading make ~75,000 objects that live as long as
    the process (types, registries, templates, compiled libraries) and almost no garbage
    (~700 objects in cycles, measured); the collector ran ~165 times during the load (~0.07
    CPU s at each kernel user's start), and every full collection afterwards walked all of
    them again (~0.05 s each). Objects frozen here that later become cyclic garbage
    are not freed: start-up objects, once. Process-wide (the collector is), so loads in
    two threads share one pause."""
    with _collector_lock:
        if _collector_pauses[0] == 0:
            _collector_pauses[1] = gc.isenabled()
            gc.disable()
        _collector_pauses[0] += 1
    try:
        yield
    finally:
        with _collector_lock:
            _collector_pauses[0] -= 1
            if _collector_pauses[0] == 0:
                gc.freeze()
                if _collector_pauses[1]:
                    gc.enable()


def _warm(*, fk: bool, ik: bool, motion: bool, envelope: bool, batch: bool) -> None:
    _start_numba()
    arm = default_rv2a()
    q = np.array([0.0, 0.0, 90.0, 0.0, 30.0, 0.0])
    wanted = {"envelope": envelope, "fk": fk, "ik": ik, "motion": motion, "batch": batch}
    # The envelope check first and the single-pose kernels next (every process tries them in
    # this order): on an empty cache the two longest compiles (~12 s and ~9 s of CPU) then
    # run in two processes side by side; the parts that run the single-pose kernels follow them.
    pending = [part for part in _ORDER if part == "single" or wanted[part]]
    pose: list = []
    while pending:
        ready = [part for part in pending if part not in _AFTER_SINGLE or "single" not in pending]
        for part in ready:  # one nobody else is compiling now
            with first_alone(part, wait=False) as mine:
                if mine:
                    _run_part(part, arm, q, pose)
                    break
        else:  # all taken: wait for one (the single-pose kernels first: the others need them)
            part = "single" if "single" in ready else ready[0]
            with first_alone(part):
                _run_part(part, arm, q, pose)
        pending.remove(part)


def _run_part(part: str, arm: RV2A, q, pose: list) -> None:
    if part == "single":
        arm.load_kernels()  # the single-pose entry points (FK and both IK forms)
        return
    if part in _AFTER_SINGLE and not pose:
        pose.append(arm.fk(q)[0])
    _PARTS[part](arm, pose[0] if pose else None, q)


_ORDER = ("envelope", "single", "fk", "ik", "motion", "batch")
_AFTER_SINGLE = frozenset({"fk", "ik", "motion", "batch"})  # they run single-pose FK or IK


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

    The kinematics service loads this way (its single-pose answers stay near a Zenoh echo
    uncompiled), and the coordinator, whose runs wait for the loading (``wait_for_kernels``)
    rather than plan with the plain copies (~1 s for the stored pick). A move's envelope
    check or an MVS path does not stay near its goal uncompiled (~100 ms against 2 ms), so
    the arm server and the CR1 simulator call ``warmup`` before they are alive."""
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


def warmup_in_thread(**parts: bool) -> Awaitable[None]:
    """Start ``warmup(**parts)`` in a thread of its own and return what to await for its end
    (its exception, if it failed), from the event loop's thread: what a server or simulator
    that must be ready when it says so runs at start, while its loop already works (a device
    server's line opens and handshakes, a simulator answers on its pty). The thread counts
    as loading from before it starts, so whatever the loop runs meanwhile takes the kernels'
    plain copies (or the plain single-pose formula) and never waits for numba or starts a
    load of its own."""
    import asyncio  # here: the library itself needs no event loop

    loop = asyncio.get_running_loop()
    done: asyncio.Future[None] = loop.create_future()

    def settle(error: BaseException | None) -> None:
        if done.done():
            return
        if error is None:
            done.set_result(None)
        else:
            done.set_exception(error)

    def load() -> None:
        error: BaseException | None = None
        try:
            warmup(**parts)
        except BaseException as exc:  # handed to the awaiting task
            error = exc
        finally:
            warming_here(False, threading.current_thread())
        with contextlib.suppress(RuntimeError):  # the loop closed meanwhile: nobody waits
            loop.call_soon_threadsafe(settle, error)

    thread = threading.Thread(target=load, name="kernel-load", daemon=True)
    warming_here(True, thread)
    thread.start()
    return done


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
