"""Loading (on an empty cache: compiling) the kernels ahead of their first use, by parts,
now or in a background thread (see armhand.kinematics._kernels for why they load lazily)."""

from __future__ import annotations

import logging
import time

import numpy as np

from ._compile_locks import first_alone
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
    parts it uses, so its first request is not the slow one.
    """
    started = time.process_time()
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
    # Process CPU (every thread's) while this ran: what `armhand bench start` reads next to it.
    _log.info("kernels loaded", extra={"fields": {"parts": ",".join(parts_loaded),
                                                  "cpu_s": round(time.process_time() - started, 3)}})


def _start_numba() -> None:
    """numba's import and the set-up of its code generator (its first cache load does that,
    ~0.7 s): outside the compile locks, so that processes on a warm cache do it side by side."""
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
