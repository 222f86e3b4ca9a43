"""A host's numba cache as it is after the services' first start, made in seconds.

The first start of a kinematics-using service on a fresh host compiles every kernel (about
30 s, longer with several services compiling at once on 2 cores). What that start leaves in
NUMBA_CACHE_DIR is what numba keeps next to the sources when it may write there: the same
index and code files, under a folder named for the source directory. The workspace's own
sources (which the wheels are built from) usually have that in-tree cache already, from the
other tests; root completes it, and the files are copied into the host's cache under the
install's folder names, owned by the service user. numba checks each index against the
source's content hash and its own version and compiles anew if they do not match: a seed that
does not fit costs time, never correctness. Nothing is written into the shared install."""

from __future__ import annotations

import hashlib
import os
import pwd
import shutil
import subprocess
import sys
from pathlib import Path

from tests.units.service_user import package_dirs

WARMUP = "import armhand.kinematics as k; k.warmup()"


def warm_workspace() -> subprocess.Popen:
    """Root compiles every kernel into the workspace's __pycache__ (about 2 s when already there)."""
    return subprocess.Popen(
        [sys.executable, "-c", WARMUP], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


def seed(python: Path, numba_cache: Path, user: pwd.struct_passwd) -> int:
    """Copy the workspace's in-tree kernel cache into `numba_cache` for the install of `python`,
    laid out as numba's NUMBA_CACHE_DIR locator names it (<dir name>_<sha1 of the install's
    dir>); the number of files copied."""
    workspace = package_dirs(Path(sys.executable), "armhand.kinematics")
    installed = package_dirs(python, "armhand.kinematics")
    copied = 0
    if not installed:  # a host without the kinematics (the hand PC) compiles nothing
        return 0
    numba_cache.mkdir(parents=True, exist_ok=True)
    os.chown(numba_cache, user.pw_uid, user.pw_gid)
    for target_dir in installed:
        source = workspace[0] / target_dir.relative_to(installed[0]) / "__pycache__"
        files = [p for p in source.glob("*") if p.suffix in (".nbi", ".nbc")] if source.is_dir() else []
        if not files:
            continue
        target = numba_cache / f"{target_dir.name}_{hashlib.sha1(str(target_dir).encode()).hexdigest()}"
        target.mkdir(exist_ok=True)
        os.chown(target, user.pw_uid, user.pw_gid)
        for path in files:
            shutil.copyfile(path, target / path.name)
            os.chown(target / path.name, user.pw_uid, user.pw_gid)
            copied += 1
    return copied
