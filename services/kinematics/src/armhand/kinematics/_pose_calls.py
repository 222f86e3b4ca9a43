"""The single-pose call adapter (_pose_calls.c): built where this machine can, else nothing.

Why: through numba's entry point one FK spends more time getting its three arrays in
(np.empty for the output, then an unboxing per array) than computing; the adapter takes
the input array, allocates the output in C and calls the same compiled formula as a C
function (_arm_pose_cfuncs), about half the time of a call.

Optional by design: it needs a C compiler and Python's headers, which uv does not bring.
Where either is missing, or anything here fails, ``single_pose_calls`` returns None and RV2A
keeps the numba entry points: the same results, a slower call. A failed build leaves a
marker so later starts do not retry it; a changed source, Python or numpy makes a new key.

The shared object goes where numba's kernel cache goes (NUMBA_CACHE_DIR, else the package's
``__pycache__``, else numba's user cache), under a name keyed by the source, the Python
build and numpy's version; it is written under a temporary name and renamed, so no process
loads half a file, and one process at a time builds it (a file lock, as for the kernels).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import logging
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np

from ._arm_params import N_SINGLE
from ._compile_locks import first_alone
from ._numba_cache import PACKAGE_DIR, _numba_user_cache, _writable

_log = logging.getLogger(__name__)
SOURCE = Path(__file__).with_name("_pose_calls.c")
MODULE_NAME = f"{__name__.rpartition('.')[0]}._pose_calls_c"
BUILD_TIMEOUT_S = 120.0
_lock = threading.Lock()
_loaded: list[ModuleType | None] = []  # empty until the first attempt, then [module or None]

PoseCall = Callable[[object], object]


def single_pose_calls(fk_vector: np.ndarray, ik_vector: np.ndarray) -> tuple[PoseCall, PoseCall] | None:
    """(fk, ik) bound to these parameter vectors, or None where the adapter is not available.

    ``fk(q)`` -> ``(T (4, 4), FL1)`` and ``ik(target)`` -> ``(8, 6)`` for a float64 ndarray of
    the kernel's shape (q (6,); target (4, 4) or (6,); any strides), None for anything else.
    Call only where the compiled kernels may load (numba's import, the cfuncs' cache).
    """
    module = adapter()
    if module is None:
        return None
    for K in (fk_vector, ik_vector):
        if K.dtype != np.float64 or K.shape != (N_SINGLE,) or not K.flags.c_contiguous:
            raise ValueError(f"the arm's parameter vectors must be C-contiguous float64 ({N_SINGLE},)")
    try:
        from ._kernels import import_numba

        import_numba()
        from . import _arm_pose_cfuncs as cfuncs
    except Exception:  # the numba entry points still serve every call
        _log.exception("single-pose cfuncs did not load; using numba's entry points")
        return None
    kernel = cfuncs.single_pose.address
    fk = module.bind(kernel, cfuncs.FK, -1, fk_vector, 4, 4, True)
    ik = module.bind(kernel, cfuncs.IK_VECTOR, cfuncs.IK_MATRIX, ik_vector, 8, 6, False)
    return fk, ik


def adapter() -> ModuleType | None:
    """The compiled adapter module, built on the first call if need be; None if it cannot be."""
    with _lock:
        if not _loaded:
            _loaded.append(_load_or_build())
        return _loaded[0]


def _load_or_build() -> ModuleType | None:
    try:
        directory = cache_dir()
        if directory is None:
            _log.info("single-pose adapter: no writable cache directory")
            return None
        target = directory / f"pose_calls-{build_key()}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"
        failed = target.with_suffix(".failed")
        if not target.exists():
            # Processes starting together on a new installation: one builds, the others
            # wait for it and load what it built (or read its failure).
            with first_alone("pose-calls"):
                if failed.exists():
                    return None
                if not target.exists() and not _build(target, failed):
                    return None
        return _import(target)
    except Exception:
        _log.exception("single-pose adapter: not loaded; using numba's entry points")
        return None


def cache_dir() -> Path | None:
    """Where the built adapter lives: numba's choice of cache place, in numba's order."""
    configured = os.environ.get("NUMBA_CACHE_DIR")
    candidates = [Path(configured)] if configured else [PACKAGE_DIR / "__pycache__", _numba_user_cache()]
    for directory in candidates:
        if _writable(directory):
            return directory
    return None


def compiler() -> list[str] | None:
    """The C compiler command: $CC, else the one Python was built with, else cc; None if none
    of them is on this machine."""
    for command in (os.environ.get("CC"), sysconfig.get_config_var("CC"), "cc"):
        words = shlex.split(command) if command else []
        if words and shutil.which(words[0]):
            return words
    return None


def build_key() -> str:
    """Changes with anything the shared object depends on: source, Python build, numpy."""
    parts = (SOURCE.read_bytes(), sys.version.encode(), str(sysconfig.get_config_var("EXT_SUFFIX")).encode(),
             np.__version__.encode(), " ".join(compiler() or ()).encode())
    return hashlib.sha256(b"\0".join(parts)).hexdigest()[:16]


def _build(target: Path, failed: Path) -> bool:
    command = compiler()
    python_include = Path(sysconfig.get_paths()["include"])
    if command is None or not (python_include / "Python.h").is_file():
        _log.info("single-pose adapter: no C compiler or no Python headers; using numba's entry points")
        return False
    fd, temporary = tempfile.mkstemp(dir=target.parent, prefix=".pose_calls-", suffix=".so")
    os.close(fd)
    try:
        result = subprocess.run(
            [*command, "-O2", "-fPIC", "-shared", f"-I{python_include}", f"-I{np.get_include()}",
             str(SOURCE), "-o", temporary],
            capture_output=True, text=True, timeout=BUILD_TIMEOUT_S, check=False,
        )
        if result.returncode != 0:
            # Remembered, so that every later start does not pay a failing compile again.
            failed.write_text(f"{shlex.join(result.args)}\n{result.stderr}", encoding="utf-8")
            _log.info("single-pose adapter: build failed (see %s); using numba's entry points", failed)
            return False
        os.replace(temporary, target)
        return True
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def _import(path: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(MODULE_NAME, str(path))
    spec = importlib.util.spec_from_file_location(MODULE_NAME, path, loader=loader)
    if spec is None:
        raise ImportError(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module
