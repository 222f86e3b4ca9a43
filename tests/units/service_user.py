"""The service user and the install, as a lab host has them: a system user made with
`useradd --system --no-create-home` (no home directory exists), and code it can read but
not write. Tests that need them are root-only (they create the user and switch to it)."""

from __future__ import annotations

import grp
import json
import os
import pwd
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.install import roles

USER = "armhand-test"  # not `armhand`: a test never touches a real installation's account
# systemd's PATH for system services.
SERVICE_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"

needs_root = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None or shutil.which("useradd") is None,
                                reason="runs services as a system user: needs root, setpriv and useradd")


def install_bin(role: str) -> Path:
    """bin/ (`armhand`, `python`) of the install a host of `role` has: that role's wheels
    alone in a venv of Debian's python (tests/install/roles.py), root-owned and world-readable,
    so read-only to the service user."""
    return roles.role_venv(role) / "bin"


def service_user() -> pwd.struct_passwd:
    """The system user, created once like a lab creates `armhand` (no home made)."""
    try:
        return pwd.getpwnam(USER)
    except KeyError:
        subprocess.run(["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", USER],
                       check=True, capture_output=True)
        return pwd.getpwnam(USER)


def as_user(argv: list[str], user: pwd.struct_passwd, extra_groups: list[str] = (),
            no_new_privs: bool = True) -> list[str]:
    """argv run as `user` with the groups systemd gives it (its own plus SupplementaryGroups=),
    no capabilities, and no way to gain privileges (NoNewPrivileges=)."""
    groups = sorted({*os.getgrouplist(user.pw_name, user.pw_gid), *(grp.getgrnam(g).gr_gid for g in extra_groups)})
    prefix = ["setpriv", f"--reuid={user.pw_uid}", f"--regid={user.pw_gid}", f"--groups={','.join(map(str, groups))}",
              "--inh-caps=-all", "--bounding-set=-all"]
    return [*prefix, *(["--no-new-privs"] if no_new_privs else []), "--", *argv]


def clean_env(user: pwd.struct_passwd, **extra: str) -> dict[str, str]:
    """What systemd hands a system service of User= (PATH, USER, LOGNAME, SHELL), without HOME:
    the home does not exist either way, and Python then looks it up in passwd."""
    return {"PATH": SERVICE_PATH, "LANG": "C.UTF-8", "USER": user.pw_name, "LOGNAME": user.pw_name,
            "SHELL": user.pw_shell, **extra}


def writable_as(user: pwd.struct_passwd, python: Path, paths: list[Path]) -> list[str]:
    """Which of `paths` the user may write (os.access as that user)."""
    code = "import json, os, sys; print(json.dumps([p for p in sys.argv[1:] if os.access(p, os.W_OK)]))"
    result = subprocess.run(as_user([str(python), "-I", "-c", code, *map(str, paths)], user), env=clean_env(user),
                            capture_output=True, text=True, timeout=30, cwd="/")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def package_dirs(python: Path, package: str) -> list[Path]:
    """Where the install keeps `package` and its subpackages, the package's own first (found
    without importing it); [] when the install has no such package."""
    code = ("import importlib.util, json, os, sys; spec = importlib.util.find_spec(sys.argv[1]); "
            "roots = list(spec.submodule_search_locations) if spec else []; "
            "print(json.dumps([r for root in roots for r, _, f in os.walk(root) if r == root or '__init__.py' in f]))")
    result = subprocess.run([str(python), "-I", "-c", code, package], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, result.stderr
    return [Path(p) for p in json.loads(result.stdout)]
