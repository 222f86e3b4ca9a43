"""Each host role's armhand wheels alone, in a fresh venv: what a lab host gets from
`pip install`, with no uv and no workspace in sight.

    from tests.install import roles
    venv = roles.role_venv("arm-pc")            # Path of the venv (built once per test run)
    subprocess.run([venv / "bin" / "armhand", "serve", "arm", "--help"], env=roles.venv_env(venv))

The wheels are built once (`uv build --all-packages`); each role's venv is made by Debian's
`/usr/bin/python3 -m venv` and filled by its own pip from those wheels (third-party packages
from the index; pip's cache makes a rerun fast). Everything lives in one directory of mode
0755, readable by every user, so a test can run a venv as a home-less system user. Do not
write into a venv (it is shared by every test of the run); point NUMBA_CACHE_DIR elsewhere
(venv_env does).

Across pytest-xdist workers the directory is one for the whole run (tests/conftest.py names
it in ARMHAND_ROLE_VENVS before the workers start and removes it at the end); file locks
make each venv built once by whichever worker asks first. Outside pytest a directory of
this process is made and removed at exit. Set ARMHAND_ROLE_VENVS yourself to keep the venvs
between runs: wheels and venvs are named by a hash of the sources and pyprojects, so a
changed tree gets new ones (old ones stay until you remove the directory). Within one run the
hash is the one taken first (tests/conftest.py names the file that holds it)."""

from __future__ import annotations

import atexit
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SYSTEM_PYTHON = Path("/usr/bin/python3")
ROOT_ENV = "ARMHAND_ROLE_VENVS"
# A file naming the run's one tag (tests/conftest.py names it before the workers start).
TAG_FILE_ENV = "ARMHAND_ROLE_TAG_FILE"

# What each host installs (README and deploy/README say the same).
ROLES: dict[str, tuple[str, ...]] = {
    "arm-pc": ("armhand-arm", "armhand-kinservice", "armhand-coordinator", "armhand-client"),
    "hand-pc": ("armhand-hand", "armhand-client"),
    "vision-pc": ("armhand-client", "armhand-coordinator"),
    "logger-pc": ("armhand-client[monitor]",),
    "operator": ("armhand-client",),
    "one-machine": ("armhand-cell",),
}

# The `armhand` subcommands each role runs; every one must be there after its install.
_CLIENT = ("arm", "arm jog", "hand", "coord", "kin", "state", "echo", "hz", "list", "doctor", "router", "schema")
ROLE_COMMANDS: dict[str, tuple[str, ...]] = {
    "arm-pc": ("serve arm", "serve kin", "serve coord", "sim cr1", "calibrate arm-timing", *_CLIENT),
    "hand-pc": ("serve hand", "sim ssc32", "hand calibrate", *_CLIENT),
    "vision-pc": ("sim vision", *_CLIENT),
    "logger-pc": ("record", "monitor", "urdf", "replay", "export", *_CLIENT),
    "operator": _CLIENT,
    "one-machine": ("demo", "up", "sim cr1", "sim ssc32", "sim vision", "serve arm", "serve hand", "serve kin",
                    "serve coord", "monitor", "record", "urdf", "replay", "export", "calibrate arm-timing",
                    "hand calibrate", *_CLIENT),
}

BUILD_TIMEOUT_S = 900.0
_lock = threading.Lock()
_root: Path | None = None
_owned_root = False
_timings: dict[str, float] = {}
_failures: dict[str, str] = {}


def uv_binary() -> str:
    """uv itself: `uv run` names it in UV; otherwise the one on PATH."""
    uv = os.environ.get("UV") or shutil.which("uv")
    if not uv:
        pytest.skip("uv is not installed: it builds the wheels")
    return uv


def venvs_root() -> Path:
    """The run's directory of wheels and venvs (mode 0755), created on first use."""
    global _root, _owned_root
    with _lock:
        if _root is None:
            named = os.environ.get(ROOT_ENV)
            if named:
                _root = Path(named)
                _root.mkdir(mode=0o755, parents=True, exist_ok=True)
            else:
                _root, _owned_root = Path(tempfile.mkdtemp(prefix="armhand-roles-")), True
                atexit.register(cleanup)
            os.chmod(_root, 0o755)  # mkdtemp makes 0700; a system user must reach the venvs
        return _root


def cleanup() -> None:
    """Remove this process's own directory (the run's shared one is tests/conftest.py's)."""
    if _root is not None and _owned_root:
        shutil.rmtree(_root, ignore_errors=True)


def timings() -> dict[str, float]:
    """Seconds each build step took in this process ("wheels-<hash>", "venv-<role>-<hash>")."""
    return dict(_timings)


class _FileLock:
    """An exclusive flock on PATH: one builder across threads and xdist workers."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self) -> None:
        self.fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
        fcntl.flock(self.fd, fcntl.LOCK_EX)

    def __exit__(self, *exc: object) -> None:
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


def _run(argv: list[str], log: Path, **kwargs) -> None:
    with log.open("a") as out:
        out.write(f"$ {' '.join(map(str, argv))}\n")
        out.flush()
        result = subprocess.run(argv, stdout=out, stderr=subprocess.STDOUT, timeout=BUILD_TIMEOUT_S, **kwargs)
    if result.returncode != 0:
        raise RuntimeError(f"{argv[0]} failed ({result.returncode}):\n{log.read_text()[-6000:]}")


def _once(name: str, build) -> Path:
    """Run build(target, log) once for the run; later callers get its result (or its error)."""
    root = venvs_root()
    target, done = root / name, root / f"{name}.done"
    with _FileLock(root / f"{name}.lock"):
        if done.exists():
            return target
        if name in _failures:  # once per process; another process (or a later run) tries again
            raise RuntimeError(_failures[name])
        started = time.monotonic()
        log = root / f"{name}.log"
        try:
            build(target, log)
        except BaseException as error:
            _failures[name] = f"building {name} failed: {error}"
            raise
        _timings[name] = time.monotonic() - started
        done.write_text(json.dumps({"seconds": _timings[name]}))
        return target


def source_fingerprint() -> str:
    """A hash of what goes into the wheels and venvs: every distribution's pyproject and src
    tree, and the roles' requirements."""
    digest = hashlib.sha256(repr(sorted(ROLES.items())).encode())
    for pyproject in sorted(ROOT.glob("**/pyproject.toml")):
        if ".venv" in pyproject.parts or pyproject.parent == ROOT:
            continue
        for path in sorted([pyproject, *(pyproject.parent / "src").rglob("*")]):
            if path.is_file() and "__pycache__" not in path.parts:
                digest.update(str(path.relative_to(ROOT)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:12]


_fingerprint: str | None = None


def _tag() -> str:
    global _fingerprint
    with _lock:
        if _fingerprint is None:
            shared = os.environ.get(TAG_FILE_ENV)
            _fingerprint = _run_tag(Path(shared)) if shared else source_fingerprint()
        return _fingerprint


def _run_tag(path: Path) -> str:
    """The tag of the whole run: the first process to ask hashes the tree, the others read
    it. Each xdist worker hashing for itself gave a worker that first asked late in the run
    another tag whenever the tree had changed meanwhile (an edit in the checkout during a
    run), and with it a second build of every venv."""
    with _FileLock(path.with_name(path.name + ".lock")):
        if path.exists():
            return path.read_text().strip()
        tag = source_fingerprint()
        path.write_text(tag)
        return tag


def _build_wheels(target: Path, log: Path) -> None:
    shutil.rmtree(target, ignore_errors=True)
    _run([uv_binary(), "build", "--all-packages", "--quiet", "-o", str(target)], log, cwd=ROOT)


def wheels_dir() -> Path:
    """Every distribution's wheel (and sdist), built once for the run."""
    return _once(f"wheels-{_tag()}", _build_wheels)


def _wheel_file(wheels: Path, requirement: str) -> str:
    """A role's requirement as the path of its local wheel (extras kept), so pip never takes
    an armhand distribution of the same name from the index; dependencies among armhand
    distributions come from --find-links."""
    name, _, extras = requirement.partition("[")
    matches = sorted(wheels.glob(name.replace("-", "_") + "-*.whl"))
    if not matches:
        raise RuntimeError(f"no wheel for {name} in {wheels}")
    return f"{matches[-1]}[{extras}" if extras else str(matches[-1])


def _system_python() -> Path:
    if not SYSTEM_PYTHON.exists():
        pytest.skip(f"{SYSTEM_PYTHON} is absent: the role venvs are made with Debian's python3")
    probe = subprocess.run([SYSTEM_PYTHON, "-c", "import venv, ensurepip"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"{SYSTEM_PYTHON} has no venv/ensurepip (Debian: apt-get install python3-venv)")
    return SYSTEM_PYTHON


def role_venv(role: str) -> Path:
    """The venv holding ROLES[role] and nothing else of armhand (built once for the run)."""
    if role not in ROLES:
        raise KeyError(f"unknown role {role!r}; roles: {', '.join(ROLES)}")
    python = _system_python()
    wheels = wheels_dir()

    def build(target: Path, log: Path) -> None:
        shutil.rmtree(target, ignore_errors=True)
        _run([str(python), "-m", "venv", str(target)], log)
        pip = [str(target / "bin" / "pip"), "install", "--disable-pip-version-check", "--no-input", "--quiet",
               "--find-links", str(wheels)]
        _run([*pip, *(_wheel_file(wheels, r) for r in ROLES[role])], log, env=_clean_env())
        _readable_by_all(target)

    return _once(f"venv-{role}-{_tag()}", build)


def build_all(roles: tuple[str, ...] | None = None) -> dict[str, Path]:
    """Every role's venv, built side by side (the wall time is mostly pip waiting)."""
    chosen = tuple(roles or ROLES)
    wheels_dir()
    with ThreadPoolExecutor(max_workers=len(chosen)) as pool:
        return dict(zip(chosen, pool.map(role_venv, chosen), strict=True))


def _readable_by_all(tree: Path) -> None:
    """a+rX over the venv whatever this process's umask: another user runs it."""
    for directory, _dirs, files in os.walk(tree):
        os.chmod(directory, os.stat(directory).st_mode | 0o555)
        for name in files:
            path = os.path.join(directory, name)
            if not os.path.islink(path):
                mode = os.stat(path).st_mode
                os.chmod(path, mode | 0o444 | (0o111 if mode & 0o100 else 0))


def _clean_env() -> dict[str, str]:
    """The environment without the workspace's venv, uv's variables or a PYTHONPATH."""
    drop = ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "CONDA_PREFIX", "PIP_REQUIRE_VIRTUALENV")
    env = {k: v for k, v in os.environ.items() if k not in drop and not k.startswith("UV_")}
    workspace_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if p != workspace_bin)
    return env


def venv_env(venv: Path, numba_cache: Path | None = None) -> dict[str, str]:
    """An environment that runs VENV's programs as a host would: its bin first on PATH, nothing
    of the workspace, numba's cache outside the shared venv."""
    env = _clean_env()
    env["PATH"] = os.pathsep.join([str(venv / "bin"), env.get("PATH", "")])
    env["VIRTUAL_ENV"] = str(venv)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["NUMBA_CACHE_DIR"] = str(numba_cache or venvs_root() / f"numba-cache-{os.getuid()}")
    return env


@pytest.fixture(scope="session")
def role_venvs() -> dict[str, Path]:
    """Every role's venv (a conftest can import this fixture to share them)."""
    return build_all()
