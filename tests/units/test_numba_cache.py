"""numba's kernel cache for a system user without a home, running a read-only install.

numba alone refuses to import a `cache=True` kernel there ("no locator available");
armhand.kinematics picks a writable private directory first (`_numba_cache`), and leaves an
administrator's NUMBA_CACHE_DIR alone. Each case runs a fresh process as the service user
with systemd's clean environment."""

from __future__ import annotations

import json
import os
import stat
import subprocess
from pathlib import Path

import pytest

from tests.units.service_user import as_user, clean_env, install_bin, needs_root, service_user

pytestmark = [needs_root, pytest.mark.install]

# Imports the kinematics, says where the kernel cache goes and whether numba's own locations
# were usable; with "compile", first runs one small kernel (about a second: it is stored).
PROBE = """
import json, os, sys
import numpy as np
import armhand.kinematics
from armhand.kinematics._numba_cache import numba_can_cache
if "compile" in sys.argv:
    from armhand.kinematics._rotation_kernels import rotation_into
    rotation_into(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros((3, 3)))
print(json.dumps({"cache_dir": os.environ.get("NUMBA_CACHE_DIR"), "numba_can_cache": numba_can_cache()}))
"""


def _run(code: str, *args: str, **env: str) -> subprocess.CompletedProcess:
    user = service_user()
    python = install_bin("arm-pc") / "python"
    return subprocess.run(as_user([str(python), "-c", code, *args], user), env=clean_env(user, **env), cwd="/",
                          capture_output=True, text=True, timeout=120)


def _probe(*args: str, **env: str) -> dict:
    result = _run(PROBE, *args, **env)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def _temp(world_dir: Path) -> Path:
    tmp = world_dir / "tmp"
    tmp.mkdir(mode=0o1777)
    tmp.chmod(0o1777)  # like /tmp (mkdir's mode is masked by the umask)
    return tmp


def _cached_kernels(directory: Path) -> list[Path]:
    return sorted(directory.rglob("*.nbi"))


def test_numba_alone_cannot_cache_there(world_dir):
    """The failure, with numba alone: a root-owned module with a cached kernel, imported by the
    home-less service user."""
    (world_dir / "kernel.py").write_text("from numba import njit\n\n@njit(cache=True)\ndef one():\n    return 1\n")
    result = _run(f"import sys; sys.path.insert(0, {str(world_dir)!r}); import kernel", TMPDIR=str(_temp(world_dir)))
    assert result.returncode != 0
    assert "no locator available" in result.stderr


def test_kinematics_imports_and_caches_in_a_private_temp_dir(world_dir):
    tmp = _temp(world_dir)
    found = _probe("compile", TMPDIR=str(tmp))
    uid = service_user().pw_uid
    assert found["numba_can_cache"] is False  # the condition holds: read-only sources, no home
    chosen = Path(found["cache_dir"])
    assert chosen == tmp / f"armhand-numba-{uid}"
    info = chosen.lstat()
    assert (info.st_uid, stat.S_IMODE(info.st_mode)) == (uid, 0o700)
    assert _cached_kernels(chosen)  # the compiled kernel was stored
    assert _probe("compile", TMPDIR=str(tmp))["cache_dir"] == str(chosen)  # the next start reuses it


def test_the_units_cache_directory_comes_first(world_dir):
    """Under systemd, CacheDirectory= sets CACHE_DIRECTORY: numba goes into it."""
    user = service_user()
    cache = world_dir / "cache"
    cache.mkdir()
    os.chown(cache, user.pw_uid, user.pw_gid)
    found = _probe(TMPDIR=str(_temp(world_dir)), CACHE_DIRECTORY=str(cache))
    assert found["cache_dir"] == str(cache / "numba")


def test_a_temp_dir_another_user_could_write_is_refused(world_dir):
    """Cache files are code: a pre-made directory that others may write is not used."""
    tmp = _temp(world_dir)
    planted = tmp / f"armhand-numba-{service_user().pw_uid}"
    planted.mkdir()
    planted.chmod(0o777)  # root's, open to everyone
    result = _run(PROBE, TMPDIR=str(tmp))
    assert result.returncode == 0, result.stderr
    chosen = Path(json.loads(result.stdout.splitlines()[-1])["cache_dir"])
    assert chosen.parent == tmp and chosen.name.startswith("armhand-numba-") and chosen != planted
    assert not _cached_kernels(planted)
    assert "not using" in result.stderr


def test_an_administrators_numba_cache_dir_is_kept(world_dir):
    user = service_user()
    chosen = world_dir / "admin-cache"
    chosen.mkdir()
    os.chown(chosen, user.pw_uid, user.pw_gid)
    found = _probe("compile", TMPDIR=str(_temp(world_dir)), NUMBA_CACHE_DIR=str(chosen))
    assert found["cache_dir"] == str(chosen)
    assert _cached_kernels(chosen)


def test_a_home_that_does_not_exist_is_no_cache(world_dir):
    """HOME set to the passwd entry's missing directory (what systemd hands a User= service)."""
    home = service_user().pw_dir
    assert not Path(home).exists()
    found = _probe(TMPDIR=str(_temp(world_dir)), HOME=home)
    assert found["numba_can_cache"] is False and found["cache_dir"].startswith(str(world_dir))
