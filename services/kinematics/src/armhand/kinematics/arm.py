"""The RV-2A arm: forward and closed-form inverse kinematics in the controller's angles.

Public angles are the controller's ``q`` in degrees (``theta = q + theta_offset``), lengths
in mm, poses 4x4 transforms or MELFA vectors ``[x, y, z, a, b, c]``
(``Trans(x, y, z) · Rot_z(c) · Rot_y(b) · Rot_x(a)``) of the tool in the world.
Every method takes one item or a batch (a leading axis N).
"""

from __future__ import annotations

import threading
from functools import lru_cache
from os import PathLike
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._arm_fk_core import fk_core
from ._arm_params import pack_frames, pack_params
from ._kernels import entry_point, kernels, warming, warming_here
from .arm_description import ArmDescription
from .transforms import as_transform, invert_transform

FloatArray = NDArray[np.float64]

# Batches at least this long run on all cores; shorter ones are not worth waking threads.
_PARALLEL_MIN_BATCH = 256
# numba's parallel runtime must not be entered by two Python threads at once (its
# fallback "workqueue" layer aborts the process); calls from e.g. Zenoh callbacks serialise.
_parallel_lock = threading.Lock()
_loader_lock = threading.Lock()
# Bound once: the single-pose fast paths spend a good part of their time on Python lookups.
_F64 = np.dtype(np.float64)
_ndarray = np.ndarray
_empty = np.empty
# Strides of a C-contiguous float64 (6,) and (4, 4): what the single-pose entry points take.
_VECTOR_STRIDES = (8,)
_MATRIX_STRIDES = (32, 8)
_POSE_SHAPE = (4, 4)
_SOLUTIONS_SHAPE = (8, 6)


class Frames(NamedTuple):
    """The transforms around the DH chain for one TOOL/BASE choice (kernel inputs)."""

    base: FloatArray  # W_0
    flange_tool: FloatArray  # {6}g{F} · F_T
    base_inv: FloatArray
    flange_tool_inv: FloatArray
    fk_vector: FloatArray  # the single-pose FK kernel's K: params, base, flange_tool
    ik_vector: FloatArray  # the single-pose IK kernel's K: params, base_inv, flange_tool_inv


class RV2A:
    """Mitsubishi RV-2A kinematics built from a description (default ``data/rv2a.toml``)."""

    def __init__(self, description: ArmDescription | None = None) -> None:
        self.description = description if description is not None else ArmDescription.from_file()
        d = self.description
        self._params = pack_params(
            d.dh_a[1], d.dh_a[2], d.dh_a[3], d.dh_d[0], d.dh_d[3], d.theta_offset, d.lower, d.upper
        )
        # Writable private copies: numba compiles a separate version for read-only arrays.
        self._lower = np.array(d.lower)
        self._upper = np.array(d.upper)
        self._default_frames = self._make_frames(np.array(d.tool), np.array(d.base))
        self._fk_vector = self._default_frames.fk_vector
        self._ik_vector = self._default_frames.ik_vector
        self._frames_cache = lru_cache(maxsize=32)(self._frames_from_bytes)
        # The single-pose kernels' compiled entry points, once loaded (see _single_pose_entries):
        # called directly they skip numba's type dispatch, most of a single pose's cost.
        self._fk_entry = None
        self._ik_entry = None
        self._ik_xyzabc_entry = None
        # Faster still, where the C call adapter could be built (_pose_calls): the same
        # kernels, called with the input array (and another frame's K); None for inputs they
        # do not take. With them, the numba entry points are not loaded.
        self._fk_call = None
        self._ik_call = None
        self._loader: threading.Thread | None = None

    @classmethod
    def from_file(cls, path: str | PathLike[str]) -> RV2A:
        """An arm built from another description file (another calibration, tool or base)."""
        return cls(ArmDescription.from_file(path))

    # -- data ---------------------------------------------------------------------------

    @property
    def lower(self) -> FloatArray:
        return self.description.lower

    @property
    def upper(self) -> FloatArray:
        return self.description.upper

    @property
    def max_speed(self) -> FloatArray:
        """Joint speed limits in deg/s."""
        return self.description.max_speed

    @property
    def max_spd(self) -> float:
        """Maximum linear tool speed in mm/s."""
        return self.description.max_spd

    def within_limits(self, q: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether joint vector(s) lie inside the joint limits (q as given, not wrapped)."""
        q = np.asarray(q, dtype=np.float64)
        ok = np.all((q >= self.description.lower) & (q <= self.description.upper), axis=-1)
        return bool(ok) if q.ndim == 1 else ok

    def limit_violations(self, q: ArrayLike) -> list[str]:
        """One sentence per joint of a single q (6,) outside its limits, e.g.
        'J3 = 200 deg is outside 50..170 deg'; empty when q is within limits."""
        q = np.asarray(q, dtype=np.float64)
        lower, upper = self.description.lower, self.description.upper
        return [
            f"J{i + 1} = {q[i]:g} deg is outside {lower[i]:g}..{upper[i]:g} deg"
            for i in range(6)
            if not lower[i] <= q[i] <= upper[i]
        ]

    # -- frames -------------------------------------------------------------------------

    def _make_frames(self, tool: FloatArray, base: FloatArray) -> Frames:
        flange_tool = np.ascontiguousarray(self.description.flange @ tool)
        base = np.ascontiguousarray(base)
        base_inv, flange_tool_inv = invert_transform(base), invert_transform(flange_tool)
        return Frames(base, flange_tool, base_inv, flange_tool_inv, pack_frames(self._params, base, flange_tool),
                      pack_frames(self._params, base_inv, flange_tool_inv))

    def _load_in_background(self) -> None:
        with _loader_lock:
            if self._loader is None:
                self._loader = threading.Thread(target=self._load_flagged, name="kernel-load", daemon=True)
                self._loader.start()

    def _load_flagged(self) -> None:
        warming_here(True)
        try:
            self.load_kernels()
        finally:
            warming_here(False)

    def load_kernels(self) -> None:
        """Load (or compile) the single-pose kernels now: FK, IK of a 4x4 and of a MELFA vector.
        Until then a single-pose FK is answered uncompiled; IK loads them on first use."""
        self._single_pose_entries()

    def single_pose_route(self) -> str:
        """Which way a single pose (default TOOL and BASE) runs now, for benchmarks and
        diagnostics: through the C call adapter, numba's entry points, or uncompiled."""
        if self._fk_call is not None:
            return "compiled kernels through the C call adapter"
        if self._fk_entry is not None:
            return "compiled kernels through numba's entry points (no C compiler to build the adapter)"
        return "uncompiled (kernels not loaded yet)"

    def _single_pose_entries(self) -> None:
        """Load the single-pose kernels: through the C adapter where it can be built
        (_pose_calls), else as numba entry points for the exact argument types the fast
        paths check for (float64 (6,) of any strides for FK; C-contiguous (4, 4) / (6,) for
        IK; the K vector)."""
        from ._pose_calls import single_pose_calls  # here: its build tools are not for every import

        calls = single_pose_calls(self._fk_vector, self._ik_vector)
        if calls is not None:
            # The entry points would serve no call then: not loading them saves ~10-18 ms of
            # a start, about what the adapter's kernel costs to load.
            self._fk_call, self._ik_call = calls
            return
        fk_kernels, ik_kernels = kernels("_arm_fk_kernels"), kernels("_arm_ik_kernels")
        K, q, T, out = self._default_frames.fk_vector, np.zeros(6), np.eye(4), np.empty((8, 6))
        self._ik_xyzabc_entry = entry_point(ik_kernels.ik_one_xyzabc_into, q, K, out)
        self._ik_entry = entry_point(ik_kernels.ik_one_into, T, K, out)
        self._fk_entry = entry_point(fk_kernels.fk_one_into, np.zeros(12)[::2], K, T)  # q of any strides

    def _frames_from_bytes(self, tool_key: bytes | None, base_key: bytes | None) -> Frames:
        tool = np.array(self.description.tool) if tool_key is None else _pose_from_key(tool_key, "tool")
        base = np.array(self.description.base) if base_key is None else _pose_from_key(base_key, "base")
        return self._make_frames(tool, base)

    def frames(self, tool: ArrayLike | None = None, base: ArrayLike | None = None) -> Frames:
        """Kernel frames for a TOOL (F_T) and BASE (W_0), each a 4x4 or MELFA vector.

        ``None`` takes the description's default. Results are cached per distinct value.
        """
        if tool is None and base is None:
            return self._default_frames
        return self._frames_cache(_pose_key(tool), _pose_key(base))

    # -- forward kinematics -------------------------------------------------------------

    def fk(
        self, q: ArrayLike, tool: ArrayLike | None = None, base: ArrayLike | None = None
    ) -> tuple[FloatArray, int] | tuple[FloatArray, NDArray[np.int64]]:
        """Tool pose(s) in the world and FL1: q (6,) -> ((4, 4), int); (N, 6) -> ((N, 4, 4), (N,))."""
        # The single-pose fast paths first, in as few Python operations as they take: the C
        # adapter checks q itself (None: not a float64 (6,) ndarray); the numba entry point
        # reads q with its strides, so any float64 (6,) will do (reading `q.strides` alone
        # would cost more than the checks here).
        call = self._fk_call
        if call is not None and tool is None and base is None:
            result = call(q)
            if result is not None:
                return result
        entry = self._fk_entry
        if (type(q) is _ndarray and q.dtype is _F64 and q.ndim == 1 and len(q) == 6
                and entry is not None and tool is None and base is None):
            T = _empty(_POSE_SHAPE)
            return T, entry(q, self._fk_vector, T)
        q = np.asarray(q, dtype=np.float64)
        if q.shape == (6,):
            K = self.frames(tool, base).fk_vector
            if call is not None:
                result = call(q, K)  # q is a float64 ndarray now: taken
                if result is not None:
                    return result
            T = np.empty(_POSE_SHAPE)
            if self._fk_entry is None:
                # No compiled FK yet: the same formula uncompiled (tens of microseconds) while
                # the kernels load in the background, rather than stalling the caller (an event
                # loop) for numba's import, a second or more.
                if not warming():
                    self._load_in_background()
                return T, fk_core(*(float(x) for x in q), K, T)
            return T, self._fk_entry(q, K, T)
        if q.ndim != 2 or q.shape[1] != 6:
            raise ValueError(f"q must have shape (6,) or (N, 6), got {q.shape}")
        if not (q.flags.c_contiguous and q.flags.writeable):
            q = np.array(q, order="C")
        f = self.frames(tool, base)
        T = np.empty((q.shape[0], 4, 4))
        flags = np.empty(q.shape[0], dtype=np.int64)
        fk_kernels = kernels("_arm_fk_kernels")
        if q.shape[0] >= _PARALLEL_MIN_BATCH:
            with _parallel_lock:
                fk_kernels.fk_parallel(q, f.fk_vector, T, flags)
        else:
            fk_kernels.fk_serial(q, f.fk_vector, T, flags)
        return T, flags

    def flag(self, q: ArrayLike) -> int | NDArray[np.int64]:
        """FL1 (0..7) of joint vector(s); independent of TOOL and BASE."""
        return self.fk(q)[1]

    # -- inverse kinematics -------------------------------------------------------------

    def ik(self, target: ArrayLike, tool: ArrayLike | None = None, base: ArrayLike | None = None) -> FloatArray:
        """All eight postures: one target -> (8, 6), N targets -> (N, 8, 6); row index = FL1.

        A target is a 4x4 transform or a MELFA vector of the tool in the world (its bottom
        row is not read). A row is NaN where that posture cannot reach the pose or breaks a
        joint limit (checked after reducing angles to [-180, 180]). Every other row
        reproduces the target through ``fk`` to 1e-6 mm and 1e-9 rad. Targets whose rotation
        is not orthonormal to 1e-9 have no solution (all NaN).

        Edge cases: a joint within 1e-9 deg of a limit is clamped onto it. Near q5 = 0 only
        J4 + J6 is determined; J4 is then moved onto its range (or, when |sin q5| is at
        rounding level, set to 0) and J6 re-solved, at an orientation cost below 1e-11 rad.
        q5 = 0 exactly is a FLIP posture (NON-FLIP needs q5 > 0), and at |q5| below ~1e-14
        deg the pose cannot tell the two apart.
        """
        call = self._ik_call
        if call is not None and tool is None and base is None:
            out = call(target)  # None unless a float64 (4, 4) or (6,) ndarray (see fk)
            if out is not None:
                return out
        if type(target) is _ndarray and target.dtype is _F64 and tool is None and base is None:
            # Single-pose fast paths (see fk): a C-contiguous (4, 4) or (6,).
            strides = target.strides
            if strides == _MATRIX_STRIDES and len(target) == 4 and self._ik_entry is not None:
                out = _empty(_SOLUTIONS_SHAPE)
                self._ik_entry(target, self._ik_vector, out)
                return out
            if strides == _VECTOR_STRIDES and len(target) == 6 and self._ik_xyzabc_entry is not None:
                out = _empty(_SOLUTIONS_SHAPE)
                self._ik_xyzabc_entry(target, self._ik_vector, out)
                return out
        arr = np.asarray(target, np.float64)
        shape = arr.shape
        if shape == (4, 4) or shape == (6,):
            if self._ik_call is None and self._ik_entry is None and not warming():
                self._single_pose_entries()
            arr = np.ascontiguousarray(arr)
            K = self.frames(tool, base).ik_vector
            call = self._ik_call
            if call is not None:
                solutions = call(arr, K)  # a float64 ndarray now: taken
                if solutions is not None:
                    return solutions
            out = np.empty(_SOLUTIONS_SHAPE)
            if self._ik_entry is None:  # kernels still loading in another thread: uncompiled
                plain_ik = kernels("_arm_ik_kernels")
                solve = plain_ik.ik_one_into if shape == (4, 4) else plain_ik.ik_one_xyzabc_into
            else:
                solve = self._ik_entry if shape == (4, 4) else self._ik_xyzabc_entry
            solve(arr, K, out)
            return out
        f = self.frames(tool, base)
        ik_kernels = kernels("_arm_ik_kernels")
        if arr.ndim == 3 and shape[1:] == (4, 4):
            matrices = arr
        elif arr.ndim == 2 and shape[1] == 6:
            matrices = np.empty((shape[0], 4, 4))
            if shape[0] >= _PARALLEL_MIN_BATCH:
                with _parallel_lock:
                    kernels("_kernel_common").xyzabc_to_matrix_batch(np.ascontiguousarray(arr), matrices)
            else:
                kernels("_kernel_common").xyzabc_to_matrix_serial(np.ascontiguousarray(arr), matrices)
        else:
            raise ValueError(f"target must be (4, 4), (6,), (N, 4, 4) or (N, 6), got {shape}")
        if not (matrices.flags.c_contiguous and matrices.flags.writeable):
            matrices = np.array(matrices, order="C")
        out = np.empty((matrices.shape[0], 8, 6))
        if matrices.shape[0] >= _PARALLEL_MIN_BATCH:
            with _parallel_lock:
                ik_kernels.ik_parallel(matrices, f.ik_vector, out)
        else:
            ik_kernels.ik_serial(matrices, f.ik_vector, out)
        return out

    def ik_best(
        self,
        target: ArrayLike,
        q_now: ArrayLike,
        flag: int | None = None,
        tool: ArrayLike | None = None,
        base: ArrayLike | None = None,
    ):
        """The solution the controller would move to from ``q_now``.

        With ``flag`` (FL1 0..7) that posture's solution; without, the posture of least joint
        travel. "Least joint travel" is modelled as the smallest largest single-joint move,
        ``max_j |q_j - q_now_j|`` (the slowest joint sets a joint move's time), ties broken by
        the sum of moves, then by the lower FL1. Joints whose range spans more than a turn
        (J6: -200..200) may be returned as the value +-360 nearest ``q_now``.

        One target -> ``(q (6,), flag)`` or None when unreachable; N targets (with q_now (6,)
        or (N, 6)) -> ``(q (N, 6) NaN where unreachable, flag (N,) -1 where unreachable)``.
        """
        solutions = self.ik(target, tool=tool, base=base)
        want = -1 if flag is None else int(flag)
        if not -1 <= want <= 7:
            raise ValueError(f"flag must be an FL1 in 0..7, got {flag}")
        q_now = np.asarray(q_now, dtype=np.float64)
        if solutions.ndim == 2:
            if q_now.shape != (6,):
                raise ValueError(f"q_now must have shape (6,), got {q_now.shape}")
            q = np.empty(6)
            row = kernels("_choose").choose_solution(solutions, q_now.copy(), want, self._lower, self._upper, q)
            return None if row < 0 else (q, int(row))
        n = solutions.shape[0]
        q_now_b = np.array(np.broadcast_to(q_now, (n, 6)), order="C")
        q = np.full((n, 6), np.nan)
        rows = np.full(n, -1, dtype=np.int64)
        kernels("_choose").choose_solutions(solutions, q_now_b, want, self._lower, self._upper, q, rows)
        return q, rows


@lru_cache(maxsize=1)
def default_rv2a() -> RV2A:
    """One shared RV2A built from the packaged description (it is immutable)."""
    return RV2A()


def _pose_key(pose: ArrayLike | None) -> bytes | None:
    if pose is None:
        return None
    arr = np.asarray(pose, dtype=np.float64)
    return str(arr.shape).encode() + b"|" + arr.tobytes()


def _pose_from_key(key: bytes, what: str) -> FloatArray:
    shape_text, data = key.split(b"|", 1)
    shape = tuple(int(s) for s in shape_text.decode().strip("()").split(",") if s.strip())
    T = np.array(as_transform(np.frombuffer(data, dtype=np.float64).reshape(shape), what=what))
    if T.shape != (4, 4):
        raise ValueError(f"{what}: expected one pose (4x4 or MELFA vector), got shape {shape}")
    return T
