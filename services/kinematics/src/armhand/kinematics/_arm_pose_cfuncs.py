"""The single-pose kernels behind one C entry, for the call adapter of _pose_calls.c: a kind,
then raw pointers to the input, K and the output; FL1 (FK) or 0 (IK) out. The formula is
the one the other kernels compile (_arm_fk_core, _arm_ik_kernels); only the way in differs.
One cfunc rather than one per kind: each loads from numba's cache on its own, ~5-8 ms of a
process's start apiece.

Imported only where the adapter was built (a cfunc compiles at import, or loads from
numba's cache). Like every kernel module, its cache checks only this file: after editing
_arm_fk_core.py, _arm_ik_kernels.py or _kernel_common.py, touch this file too.
"""

from __future__ import annotations

from numba import carray, cfunc, types

from ._arm_fk_kernels import _fk_core
from ._arm_ik_kernels import ik_one_into, ik_one_xyzabc_into
from ._arm_params import N_SINGLE

# The kinds: what the input is and what is written.
FK = 0  # q (6 doubles) -> T (16 doubles, row-major); returns FL1
IK_MATRIX = 1  # a 4x4 pose (16 doubles, row-major) -> all eight postures (8 x 6 doubles)
IK_VECTOR = 2  # a MELFA vector (6 doubles) -> all eight postures (8 x 6 doubles)

_DOUBLES = types.CPointer(types.float64)


@cfunc(types.int64(types.int64, _DOUBLES, _DOUBLES, _DOUBLES), cache=True, error_model="numpy")
def single_pose(kind, input_data, K_data, output_data):
    K = carray(K_data, (N_SINGLE,))
    if kind == FK:
        q = carray(input_data, (6,))
        return _fk_core(q[0], q[1], q[2], q[3], q[4], q[5], K, carray(output_data, (4, 4)))
    if kind == IK_MATRIX:
        ik_one_into(carray(input_data, (4, 4)), K, carray(output_data, (8, 6)))
    else:
        ik_one_xyzabc_into(carray(input_data, (6,)), K, carray(output_data, (8, 6)))
    return 0
