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

from . import _arm_fk_kernels as fk_kernels
from . import _arm_ik_kernels as ik_kernels
from ._choose import choose_solution, choose_solutions
from ._kernel_common import pack_params, xyzabc_to_matrix_batch
from .arm_description import ArmDescription
from .transforms import as_transform, invert_transform

FloatArray = NDArray[np.float64]

# Batches at least this long run on all cores; shorter ones are not worth waking threads.
_PARALLEL_MIN_BATCH = 256
# numba's parallel runtime must not be entered by two Python threads at once (its
# fallback "workqueue" layer aborts the process); calls from e.g. Zenoh callbacks serialise.
_parallel_lock = threading.Lock()


class Frames(NamedTuple):
    """The transforms around the DH chain for one TOOL/BASE choice (kernel inputs)."""

    base: FloatArray  # W_0
    flange_tool: FloatArray  # {6}g{F} · F_T
    base_inv: FloatArray
    flange_tool_inv: FloatArray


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
        self._frames_cache = lru_cache(maxsize=32)(self._frames_from_bytes)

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
        return Frames(base, flange_tool, invert_transform(base), invert_transform(flange_tool))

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
        q = q if type(q) is np.ndarray and q.dtype == np.float64 else np.asarray(q, dtype=np.float64)
        if q.shape == (6,):
            f = self.frames(tool, base)
            if not (q.flags.c_contiguous and q.flags.writeable):
                q = q.copy()
            T, flag = fk_kernels.fk_one(q, self._params, f.base, f.flange_tool)
            return T, int(flag)
        if q.ndim != 2 or q.shape[1] != 6:
            raise ValueError(f"q must have shape (6,) or (N, 6), got {q.shape}")
        if not (q.flags.c_contiguous and q.flags.writeable):
            q = np.array(q, order="C")
        f = self.frames(tool, base)
        T = np.empty((q.shape[0], 4, 4))
        flags = np.empty(q.shape[0], dtype=np.int64)
        if q.shape[0] >= _PARALLEL_MIN_BATCH:
            with _parallel_lock:
                fk_kernels.fk_parallel(q, self._params, f.base, f.flange_tool, T, flags)
        else:
            fk_kernels.fk_serial(q, self._params, f.base, f.flange_tool, T, flags)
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
        f = self.frames(tool, base)
        arr = target if type(target) is np.ndarray and target.dtype == np.float64 else np.asarray(target, np.float64)
        shape = arr.shape
        if shape == (4, 4) or shape == (6,):
            if not (arr.flags.c_contiguous and arr.flags.writeable):
                arr = arr.copy()
            if shape == (4, 4):
                return ik_kernels.ik_one(arr, self._params, f.base_inv, f.flange_tool_inv)
            return ik_kernels.ik_one_xyzabc(arr, self._params, f.base_inv, f.flange_tool_inv)
        if arr.ndim == 3 and shape[1:] == (4, 4):
            matrices = arr
        elif arr.ndim == 2 and shape[1] == 6:
            matrices = np.empty((shape[0], 4, 4))
            with _parallel_lock:
                xyzabc_to_matrix_batch(np.ascontiguousarray(arr), matrices)
        else:
            raise ValueError(f"target must be (4, 4), (6,), (N, 4, 4) or (N, 6), got {shape}")
        if not (matrices.flags.c_contiguous and matrices.flags.writeable):
            matrices = np.array(matrices, order="C")
        out = np.empty((matrices.shape[0], 8, 6))
        if matrices.shape[0] >= _PARALLEL_MIN_BATCH:
            with _parallel_lock:
                ik_kernels.ik_parallel(matrices, self._params, f.base_inv, f.flange_tool_inv, out)
        else:
            ik_kernels.ik_serial(matrices, self._params, f.base_inv, f.flange_tool_inv, out)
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
            row = choose_solution(solutions, q_now.copy(), want, self._lower, self._upper, q)
            return None if row < 0 else (q, int(row))
        n = solutions.shape[0]
        q_now_b = np.array(np.broadcast_to(q_now, (n, 6)), order="C")
        q = np.full((n, 6), np.nan)
        rows = np.full(n, -1, dtype=np.int64)
        choose_solutions(solutions, q_now_b, want, self._lower, self._upper, q, rows)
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
