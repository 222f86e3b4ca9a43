"""One process at a time compiles a part of the kernels into a shared cache.

A cell started on an empty kernel cache (a new installation) runs four processes that load
the same kernels (arm server, CR1 simulator, coordinator, kinematics service); each would
compile them itself, all at once, for about 85 s of CPU in all where one compile of every
kernel is about 29 s. So each warm-up part takes a file lock while it runs: the first process
there holds it; one that finds it held goes on with its other parts first, then waits until
it is free and loads from the cache what the holder compiled. The processes so compile
different parts side by side. On a warm cache a part takes milliseconds under its lock.

The lock lives in NUMBA_CACHE_DIR when set (a unit's private CacheDirectory=), else in the
temporary directory under a name of this user and cache location. A lock that cannot be
opened is skipped: the part then runs unlocked, as it would without this module.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ._numba_cache import PACKAGE_DIR


def lock_path(part: str) -> Path:
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache:
        return Path(cache) / f"armhand-warmup-{part}.lock"
    tag = hashlib.sha256(str(PACKAGE_DIR).encode()).hexdigest()[:12]
    return Path(tempfile.gettempdir()) / f"armhand-warmup-{os.getuid()}-{tag}-{part}.lock"


@contextlib.contextmanager
def first_alone(part: str, *, wait: bool = True) -> Iterator[bool]:
    """Run the block holding `part`'s lock (yields True), or, when another process holds it:
    with `wait`, after that process is done, unlocked (yields True); without, at once and
    unlocked, yielding False: the caller skips the part for now and comes back to it."""
    try:
        path = lock_path(part)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:
        yield True
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            free = True
        except BlockingIOError:
            free = False
            if wait:
                fcntl.flock(fd, fcntl.LOCK_SH)  # blocks until the holder is done
                fcntl.flock(fd, fcntl.LOCK_UN)
        yield free or wait
    finally:
        os.close(fd)  # releases a lock still held
