"""A writable place for numba's on-disk kernel cache, chosen before any kernel module loads.

Every kernel here is ``@njit(cache=True)``. numba stores the machine code in ``__pycache__``
next to the sources, else in the user's cache directory (``$XDG_CACHE_HOME/numba`` or
``~/.cache/numba``), and *raises* at import ("cannot cache function ...: no locator
available") when neither is writable. That is exactly a service's situation: a system user
without a home running a root-owned, read-only install. So, only when ``NUMBA_CACHE_DIR`` is
unset (an administrator's choice always wins) and neither default works, this points
``NUMBA_CACHE_DIR`` at the first usable of:

1. ``$CACHE_DIRECTORY/numba``: the unit's own ``CacheDirectory=`` (systemd sets the variable);
2. ``<tmp>/armhand-numba-<uid>``: mode 0700, reused only if this user owns it and nobody else
   can write it (cache files are code that numba loads);
3. a fresh private temporary directory: kernels compile on every start, but the import works.

The variable is exported, so child processes agree. Nothing here raises: a failed probe only
moves on to the next candidate.
"""

from __future__ import annotations

import logging
import os
import stat
import sys
import tempfile
from pathlib import Path

_log = logging.getLogger(__name__)
PACKAGE_DIR = Path(__file__).resolve().parent


def _writable(directory: Path) -> bool:
    """numba's own test for a cache directory: it can be created and a file written in it."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def _numba_user_cache() -> Path:
    # numba.misc.appdirs' user_cache_dir on Linux, without importing numba (its config reads
    # NUMBA_CACHE_DIR once, at import).
    return Path(os.getenv("XDG_CACHE_HOME", os.path.expanduser("~/.cache"))) / "numba"


def _source_dirs() -> list[Path]:
    """Every directory of this package that holds Python modules (where in-tree caches go)."""
    return [Path(root) for root, _, files in os.walk(PACKAGE_DIR) if "__init__.py" in files]


def numba_can_cache() -> bool:
    """Whether numba's default locators will find a writable place for every kernel module."""
    return all(_writable(d / "__pycache__") for d in _source_dirs()) or _writable(_numba_user_cache())


def _private_dir(directory: Path) -> bool:
    """Create `directory` 0700, or accept it if it is ours, a real directory and not writable by
    others: a cache another user could write would let them run code as this one."""
    try:
        directory.mkdir(mode=0o700, exist_ok=True)
        info = os.lstat(directory)
    except OSError:
        return False
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o022:
        _log.warning("numba cache: not using %s (owned by uid %d, mode %o)", directory, info.st_uid,
                     stat.S_IMODE(info.st_mode))
        return False
    return _writable(directory)


def _candidates():
    systemd_cache = os.environ.get("CACHE_DIRECTORY", "").split(":")[0]
    if systemd_cache:
        yield Path(systemd_cache) / "numba", _writable
    try:
        temp = Path(tempfile.gettempdir())
    except OSError:  # no usable temporary directory at all
        return
    yield temp / f"armhand-numba-{os.getuid()}", _private_dir
    try:
        yield Path(tempfile.mkdtemp(prefix="armhand-numba-")), _writable
    except OSError:
        return


def ensure_cache_dir() -> str | None:
    """Set NUMBA_CACHE_DIR if numba could not cache otherwise; return the directory chosen."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    try:
        if numba_can_cache():
            return None
        for directory, usable in _candidates():
            if usable(directory):
                return _use(directory)
    except Exception:  # a probe must never stop the import; numba then reports what it finds
        _log.exception("numba cache: could not choose a directory")
        return None
    _log.warning("numba cache: no writable directory; set NUMBA_CACHE_DIR")
    return None


def _use(directory: Path) -> str:
    os.environ["NUMBA_CACHE_DIR"] = str(directory)
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba imported before us: make it read the variable again
        config.reload_config()
    _log.info("numba cache: %s (sources and the user cache are not writable)", directory)
    return str(directory)
