"""The single-pose fast paths of FK and IK: the C call adapter (where it could be built) and
numba's entry points (everywhere else) return exactly what the batch kernels return, for
every input they take; every other input goes the general way; a machine without a C
compiler, or with one that fails, gets the numba entry points."""

from __future__ import annotations

import gc
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from armhand.kinematics import RV2A, _pose_calls, matrix_to_xyzabc
from armhand.kinematics._arm_params import N_SINGLE
from tests.kinematics.kin_reference import LOWER, UPPER

ADAPTER_BUILT = _pose_calls.adapter() is not None


def _numba_only_arm() -> RV2A:
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_pose_calls, "single_pose_calls", lambda fk_vector, ik_vector: None)
        arm = RV2A()
        arm.load_kernels()
    assert arm._fk_call is None and arm._ik_call is None and arm._fk_entry is not None
    assert "numba's entry points" in arm.single_pose_route()
    return arm


def _adapter_arm() -> RV2A:
    if not ADAPTER_BUILT:
        pytest.skip("no C compiler or Python headers here: the adapter is not built")
    arm = RV2A()
    assert arm.single_pose_route().startswith("uncompiled")
    arm.load_kernels()
    assert arm._fk_call is not None and arm._ik_call is not None
    assert arm._fk_entry is None and arm._ik_entry is None  # not loaded: they would serve no call
    assert "C call adapter" in arm.single_pose_route()
    return arm


@pytest.fixture(scope="module", params=["adapter", "numba entry point"])
def arm(request) -> RV2A:
    return _adapter_arm() if request.param == "adapter" else _numba_only_arm()


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def batch_fk(arm: RV2A, q) -> tuple[np.ndarray, int]:
    T, flags = arm.fk(np.array([np.asarray(q, dtype=np.float64)]))  # the serial batch kernel
    return T[0], int(flags[0])


def batch_ik(arm: RV2A, target) -> np.ndarray:
    return arm.ik(np.array([np.asarray(target, dtype=np.float64)]))[0]


# -- results: bit for bit the batch kernels' ------------------------------------------------


def test_fk_of_random_postures_is_the_batch_kernels(arm):
    q = np.random.default_rng(40).uniform(LOWER, UPPER, (2000, 6))
    T_batch, flags_batch = arm.fk(q)
    for i in range(len(q)):
        T, flag = arm.fk(q[i].copy())
        assert type(flag) is int and flag == flags_batch[i]
        assert same_bits(T, T_batch[i])


def test_ik_of_random_poses_is_the_batch_kernels(arm):
    q = np.random.default_rng(41).uniform(LOWER, UPPER, (1000, 6))
    T_batch, _ = arm.fk(q)
    vectors = matrix_to_xyzabc(T_batch)
    by_matrix, by_vector = arm.ik(T_batch), arm.ik(vectors)
    for i in range(len(q)):
        assert same_bits(arm.ik(T_batch[i].copy()), by_matrix[i])
        assert same_bits(arm.ik(vectors[i].copy()), by_vector[i])


def test_results_are_fresh_arrays(arm):
    q = np.array([10.0, 30.0, 100.0, 20.0, 45.0, 30.0])
    (T1, _), (T2, _) = arm.fk(q), arm.fk(q)
    assert T1 is not T2 and not np.shares_memory(T1, T2)
    for result in (T1, arm.ik(T1), arm.ik(matrix_to_xyzabc(T1))):
        assert type(result) is np.ndarray and result.dtype == np.float64
        assert result.flags.c_contiguous and result.flags.writeable and result.flags.owndata
    expected = T1.copy()
    T1[:] = 0.0  # the caller owns it: the next call is not affected
    assert same_bits(arm.fk(q)[0], expected)


# -- which inputs the fast paths take, and that the others go the general way --------------

Q = np.array([-35.0, 20.0, 110.0, 60.0, -45.0, 100.0])


def _unaligned(values: np.ndarray) -> np.ndarray:
    raw = np.frombuffer(b"\0" + values.astype(np.float64).tobytes(), dtype=np.uint8)
    array = raw[1:].view(np.float64).reshape(values.shape)
    assert not array.flags.aligned
    return array


def _strided(values: np.ndarray) -> np.ndarray:
    wide = np.zeros(values.shape[:-1] + (values.shape[-1] * 2,))
    wide[..., ::2] = values
    return wide[..., ::2]


def _read_only(values: np.ndarray) -> np.ndarray:
    array = values.copy()
    array.flags.writeable = False
    return array


class _Subclass(np.ndarray):
    pass


# (what, input, whether a fast path takes it)
VECTOR_INPUTS = [
    ("contiguous", lambda v: v.copy(), True),
    ("every other element", _strided, True),
    ("reversed (negative stride)", lambda v: v[::-1].copy()[::-1], True),
    ("a column of a matrix", lambda v: np.stack([v, v], axis=1)[:, 0], True),
    ("read-only", _read_only, True),
    ("unaligned", _unaligned, True),
    ("zero stride (broadcast)", lambda v: np.broadcast_to(v[:1], (6,)), True),
    ("float32", lambda v: v.astype(np.float32), False),
    ("int64", lambda v: np.round(v).astype(np.int64), False),
    ("big-endian float64", lambda v: v.astype(">f8"), False),
    ("list", lambda v: v.tolist(), False),
    ("tuple", lambda v: tuple(v.tolist()), False),
    ("ndarray subclass", lambda v: v.copy().view(_Subclass), False),
    ("a batch of one", lambda v: v[None].copy(), False),
]


def _fast_call_takes(call, x) -> bool:
    return call is not None and call(x) is not None


@pytest.mark.parametrize(("what", "make", "fast"), VECTOR_INPUTS, ids=[c[0] for c in VECTOR_INPUTS])
def test_fk_inputs(arm, what, make, fast):
    q = make(Q)
    if arm._fk_call is not None:
        assert _fast_call_takes(arm._fk_call, q) == fast
    T, flag = arm.fk(q)
    if np.ndim(q) == 2:  # a batch takes the batch kernel
        assert T.shape == (1, 4, 4) and flag.shape == (1,)
        T, flag = T[0], int(flag[0])
    reference_T, reference_flag = batch_fk(arm, q if np.ndim(q) == 1 else q[0])
    assert same_bits(T, reference_T) and flag == reference_flag
    assert type(T) is np.ndarray


MATRIX_INPUTS = [
    ("C-contiguous", lambda M: M.copy(), True),
    ("Fortran order", lambda M: np.asfortranarray(M), True),
    ("every other column", _strided, True),
    ("read-only", _read_only, True),
    ("unaligned", _unaligned, True),
    ("float32", lambda M: M.astype(np.float32), False),
    ("big-endian float64", lambda M: M.astype(">f8"), False),
    ("nested lists", lambda M: M.tolist(), False),
    ("ndarray subclass", lambda M: M.copy().view(_Subclass), False),
    ("a batch of one", lambda M: M[None].copy(), False),
]


@pytest.mark.parametrize(("what", "make", "fast"), MATRIX_INPUTS, ids=[c[0] for c in MATRIX_INPUTS])
def test_ik_matrix_inputs(arm, what, make, fast):
    M = make(arm.fk(Q)[0])
    if arm._ik_call is not None:
        assert _fast_call_takes(arm._ik_call, M) == fast
    solutions = arm.ik(M)
    if np.ndim(M) == 3:
        assert solutions.shape == (1, 8, 6)
        solutions = solutions[0]
    assert same_bits(solutions, batch_ik(arm, M if np.ndim(M) == 2 else M[0]))


@pytest.mark.parametrize(("what", "make", "fast"), VECTOR_INPUTS, ids=[c[0] for c in VECTOR_INPUTS])
def test_ik_vector_inputs(arm, what, make, fast):
    v = make(matrix_to_xyzabc(arm.fk(Q)[0]))
    if arm._ik_call is not None:
        assert _fast_call_takes(arm._ik_call, v) == fast
    solutions = arm.ik(v)
    if np.ndim(v) == 2:
        solutions = solutions[0]
    assert same_bits(solutions, batch_ik(arm, v if np.ndim(v) == 1 else v[0]))


@pytest.mark.parametrize("shape", [(), (5,), (7,), (6, 1), (3, 4), (4, 3), (2, 6, 1)])
def test_wrong_shapes_are_refused_the_general_way(arm, shape):
    x = np.ones(shape)
    for call in (arm._fk_call, arm._ik_call):
        if call is not None:
            assert call(x) is None
    if shape != (3, 4):  # (3, 4) is a batch of three q for FK
        with pytest.raises(ValueError, match="q must have shape"):
            arm.fk(x)
    with pytest.raises(ValueError, match="target must be"):
        arm.ik(x)


@pytest.mark.parametrize("x", [None, 3.0, "q", object()], ids=["None", "float", "str", "object"])
def test_what_is_not_an_array_is_left_to_the_general_path(arm, x):
    for call in (arm._fk_call, arm._ik_call):
        if call is not None:
            assert call(x) is None


def test_each_arm_answers_with_its_own_description(arm, monkeypatch):
    """Two arms in one process (another TOOL and BASE in the description): each fast path
    reads its own parameters, not the first arm's."""
    from dataclasses import replace

    from armhand.kinematics import ArmDescription, xyzabc_to_matrix

    tool, base = [0.0, 0.0, 120.0, 0.0, 0.0, 0.0], [50.0, 0.0, 10.0, 0.0, 0.0, 30.0]
    other = RV2A(replace(ArmDescription.from_file(), tool=xyzabc_to_matrix(tool), base=xyzabc_to_matrix(base)))
    if arm._fk_call is None:  # the same route as `arm`
        monkeypatch.setattr(_pose_calls, "single_pose_calls", lambda fk_vector, ik_vector: None)
    other.load_kernels()
    assert (other._fk_call is None) == (arm._fk_call is None)
    T, flag = other.fk(Q)
    T_explicit, flag_explicit = arm.fk(Q, tool=tool, base=base)
    assert np.abs(T - T_explicit).max() < 1e-12 and flag == flag_explicit
    assert not np.allclose(T, arm.fk(Q)[0])
    assert same_bits(other.ik(T), batch_ik(other, T))


def test_tool_or_base_takes_the_general_path(arm):
    tool, base = [10.0, -20.0, 150.0, 30.0, -45.0, 60.0], [200.0, -100.0, 50.0, 5.0, -10.0, 90.0]
    for kwargs in ({"tool": tool}, {"base": base}, {"tool": tool, "base": base}):
        T, flag = arm.fk(Q, **kwargs)
        T_batch, flags = arm.fk(Q[None], **kwargs)
        assert same_bits(T, T_batch[0]) and flag == flags[0]
        assert not same_bits(T, arm.fk(Q)[0])
        assert same_bits(arm.ik(T, **kwargs), arm.ik(T[None], **kwargs)[0])


# -- the adapter module ----------------------------------------------------------------


@pytest.mark.skipif(not ADAPTER_BUILT, reason="no C compiler or Python headers here")
def test_bind_checks_what_it_is_given():
    module = _pose_calls.adapter()
    K = np.zeros(N_SINGLE)
    from armhand.kinematics import _arm_pose_cfuncs as cfuncs

    kernel = cfuncs.single_pose.address
    with pytest.raises(ValueError, match="K must be"):
        module.bind(kernel, cfuncs.FK, -1, K.astype(np.float32), 4, 4, True)
    with pytest.raises(ValueError, match="K must be"):
        module.bind(kernel, cfuncs.FK, -1, np.zeros(2 * N_SINGLE)[::2], 4, 4, True)
    with pytest.raises(ValueError, match="no kernel address"):
        module.bind(0, cfuncs.FK, -1, K, 4, 4, True)
    with pytest.raises(ValueError, match="no input kind"):
        module.bind(kernel, -1, -1, K, 4, 4, True)
    with pytest.raises(ValueError, match="the arm's parameter vectors"):
        _pose_calls.single_pose_calls(np.zeros(N_SINGLE - 1), K)
    call = module.bind(kernel, cfuncs.FK, -1, K, 4, 4, True)
    with pytest.raises(TypeError, match="takes the input"):
        call(Q, K, K)
    with pytest.raises(TypeError, match="takes the input"):
        call()
    for other_K in (np.zeros(N_SINGLE - 1), np.zeros(N_SINGLE, dtype=np.float32), np.zeros(2 * N_SINGLE)[::2],
                    np.zeros((1, N_SINGLE)), [0.0] * N_SINGLE):
        with pytest.raises(ValueError, match="K must be"):
            call(Q, other_K)


@pytest.mark.skipif(not ADAPTER_BUILT, reason="no C compiler or Python headers here")
def test_a_bound_call_keeps_its_parameter_vector():
    reference = RV2A()
    reference.load_kernels()
    expected = reference.fk(Q)
    fk, _ = _pose_calls.single_pose_calls(reference._fk_vector.copy(), reference._ik_vector.copy())
    gc.collect()
    T, flag = fk(Q)
    assert same_bits(T, expected[0]) and flag == expected[1]


def _fake_compiler(tmp_path: Path, exit_code: int) -> tuple[list[str], Path]:
    calls = tmp_path / "compiler-calls"
    script = tmp_path / "fake-cc"
    script.write_text(f"#!/bin/sh\necho run >> {calls}\necho 'fake: no such header' >&2\nexit {exit_code}\n")
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    return [str(script)], calls


def test_no_compiler_means_the_numba_entry_points(tmp_path, monkeypatch):
    monkeypatch.setattr(_pose_calls, "cache_dir", lambda: tmp_path)
    monkeypatch.setattr(_pose_calls, "compiler", lambda: None)
    assert _pose_calls._load_or_build() is None
    assert list(tmp_path.iterdir()) == []  # nothing built, nothing marked: a compiler may come


def test_a_failed_build_is_not_retried(tmp_path, monkeypatch):
    command, calls = _fake_compiler(tmp_path, exit_code=1)
    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setattr(_pose_calls, "cache_dir", lambda: cache)
    monkeypatch.setattr(_pose_calls, "compiler", lambda: command)
    assert _pose_calls._load_or_build() is None
    assert _pose_calls._load_or_build() is None
    assert calls.read_text().split() == ["run"]
    (marker,) = cache.glob("*.failed")
    assert "fake: no such header" in marker.read_text()
    assert not [p for p in cache.iterdir() if p.suffix == ".so"]  # no half-written object left


def test_an_arm_without_the_adapter_still_answers(monkeypatch):
    monkeypatch.setattr(_pose_calls, "_loaded", [None])  # as on a machine that could not build it
    arm = RV2A()
    arm.load_kernels()
    assert arm._fk_call is None and arm._ik_call is None
    T, flag = arm.fk(Q)
    assert same_bits(T, batch_fk(arm, Q)[0]) and flag == batch_fk(arm, Q)[1]
    assert same_bits(arm.ik(T), batch_ik(arm, T))


@pytest.mark.skipif(_pose_calls.compiler() is None, reason="no C compiler here")
def test_a_fresh_build_loads(tmp_path, monkeypatch):
    if not (Path(_pose_calls.sysconfig.get_paths()["include"]) / "Python.h").is_file():
        pytest.skip("no Python headers here")
    monkeypatch.setattr(_pose_calls, "cache_dir", lambda: tmp_path)
    module = _pose_calls._load_or_build()
    assert module is not None and hasattr(module, "bind")
    (built,) = tmp_path.glob("pose_calls-*")
    assert built.name.startswith(f"pose_calls-{_pose_calls.build_key()}")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".pose_calls-")]
    assert os.access(built, os.R_OK)
