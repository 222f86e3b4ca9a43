"""A service started from its unit file as systemd would start it, without systemd: the unit's
own ExecStart= and Environment=, its specifiers, User=/Group=/SupplementaryGroups=,
NoNewPrivileges=, UMask=, MemoryDenyWriteExecute=, CapabilityBoundingSet= (empty), the
directories of CacheDirectory=/StateDirectory=/ConfigurationDirectory= with the owner and mode
systemd gives them and the variables it sets, a private TMPDIR for PrivateTmp=, the working
directory /, and systemd's clean environment.

What needs systemd itself (mount namespaces, device cgroups, seccomp, restarts) is not
emulated: `systemd-analyze verify` and the static tests cover those settings. Each host of
the lab is a folder standing for its root: `<host>/etc/armhand` replaces /etc/armhand,
`<host>/var/cache` and `<host>/var/lib` are %C and %S."""

from __future__ import annotations

import atexit
import functools
import os
import pwd
import shutil
import signal
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from tests.fixtures.polling import wait_until  # noqa: F401  (the folder's tests take it from here)
from tests.units.service_user import as_user, clean_env
from tests.units.unit_files import Unit, environment, exec_argv

LAUNCHER = Path(__file__).with_name("unit_launch.py")
INSTALL_BIN = "/opt/armhand/bin/"
CONFIG_DIR = "/etc/armhand/"



@dataclass
class Host:
    """One lab host: a folder standing for its root."""

    name: str
    root: Path

    def __post_init__(self) -> None:
        for path in (self.etc, self.root / "var" / "cache", self.root / "var" / "lib", self.root / "tmp"):
            path.mkdir(parents=True, exist_ok=True)
            path.chmod(0o755)

    @property
    def etc(self) -> Path:
        return self.root / "etc" / "armhand"

    @property
    def roots(self) -> dict[str, str]:
        """What %C, %S and %E mean on this host (systemd's /var/cache, /var/lib, /etc)."""
        return {"C": str(self.root / "var" / "cache"), "S": str(self.root / "var" / "lib"), "E": str(self.root / "etc")}


# (setting, specifier of its root, variable systemd sets, owned by the service user)
DIRECTORIES = (("CacheDirectory", "C", "CACHE_DIRECTORY", True), ("StateDirectory", "S", "STATE_DIRECTORY", True),
               ("ConfigurationDirectory", "E", "CONFIGURATION_DIRECTORY", False))


def unit_directories(unit: Unit, roots: dict[str, str], user: pwd.struct_passwd,
                     real=Path) -> dict[str, str]:
    """Make the unit's directories as systemd does before ExecStart; their variables.
    `roots` say what %C %S %E are for the service; `real(path)` is where such a path is on
    this test's disk (itself, unless the service sees its own mounts)."""
    env = {}
    for setting, root, variable, owned in DIRECTORIES:
        names = [name for value in unit.values("Service", setting) for name in value.split()]
        if not names:
            continue
        mode = int(unit.value("Service", f"{setting}Mode", "0755"), 8)
        paths = []
        for name in names:
            path = f"{roots[root]}/{name}"
            made = real(path)
            made.mkdir(parents=True, exist_ok=True)
            if owned:
                os.chown(made, user.pw_uid, user.pw_gid)
            made.chmod(mode)
            paths.append(path)
        env[variable] = ":".join(paths)
    return env


@functools.cache
def _readable_launcher() -> Path:
    """unit_launch.py where the service user can read it: the checkout may sit in a folder
    only root can enter (a clone under a 0700 temp dir)."""
    folder = Path(tempfile.mkdtemp(prefix="armhand-launch-"))
    folder.chmod(0o755)
    copy = folder / LAUNCHER.name
    shutil.copyfile(LAUNCHER, copy)
    copy.chmod(0o644)
    atexit.register(shutil.rmtree, folder, True)
    return copy


def service_command(unit: Unit, roots: dict[str, str], user: pwd.struct_passwd, python: Path, *, real=Path,
                    private_tmp: Path | None = None, localize=None) -> tuple[list[str], dict[str, str]]:
    """The argv and environment systemd starts `unit`'s service with: its User and groups,
    NoNewPrivileges, UMask and MemoryDenyWriteExecute (through unit_launch.py, run by the
    install's `python`), its Environment and directories (made now), PrivateTmp in
    `private_tmp`. `localize(word)` rewrites the argv's words where the test keeps the files."""
    if unit.value("Service", "User") is None:
        raise ValueError(f"{unit.name} has no User=: it would run as root")
    env = clean_env(user) | environment(unit, roots) | unit_directories(unit, roots, user, real)
    if unit.flag("Service", "PrivateTmp") and private_tmp is not None:
        private_tmp.mkdir(parents=True, exist_ok=True)
        private_tmp.chmod(0o1777)
        env["TMPDIR"] = str(private_tmp)
    argv = exec_argv(unit, roots, env)
    if localize is not None:
        argv = [localize(word) for word in argv]
    launcher = [str(python), "-I", "-S", str(_readable_launcher()), "--umask", unit.value("Service", "UMask", "0022")]
    if unit.flag("Service", "MemoryDenyWriteExecute"):
        launcher.append("--memory-deny-write-execute")
    groups = [g for value in unit.values("Service", "SupplementaryGroups") for g in value.split()]
    return as_user([*launcher, "--", *argv], user, groups, no_new_privs=unit.flag("Service", "NoNewPrivileges")), env


class ServiceProcess:
    """One unit's service process, its output in `<log_dir>/<name>.log`."""

    def __init__(self, name: str, unit: Unit, host: Host, bin_dir: Path, user: pwd.struct_passwd, log_dir: Path,
                 replace: dict[str, str] | None = None):
        """`replace`: further text to change in the argv (e.g. a fixed port the unit names)."""
        self.name, self.unit, self.host = name, unit, host
        self.argv, self.env = service_command(unit, host.roots, user, bin_dir / "python",
                                              private_tmp=host.root / "tmp" / unit.name,
                                              localize=lambda word: self._localize(word, bin_dir, replace or {}))
        exec_start = " ".join(unit.values("Service", "ExecStart"))
        for old in replace or {}:
            if old not in exec_start:
                raise ValueError(f"{unit.name}: ExecStart has no {old!r} to replace")
        self.log_path = log_dir / f"{name}.log"
        self.process: subprocess.Popen | None = None

    def _localize(self, word: str, bin_dir: Path, replace: dict[str, str]) -> str:
        word = word.replace(INSTALL_BIN, f"{bin_dir}/").replace(CONFIG_DIR, f"{self.host.etc}/")
        for old, new in replace.items():
            word = word.replace(old, new)
        return word

    def start(self) -> ServiceProcess:
        with open(self.log_path, "wb") as log:
            self.process = subprocess.Popen(self.argv, env=self.env, cwd="/", stdin=subprocess.DEVNULL, stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def terminate(self) -> None:
        """systemctl stop: SIGTERM (KillSignal=) to the main process."""
        if self.running():
            self.process.send_signal(signal.SIGTERM)

    def wait(self, timeout: float) -> int | None:
        """The exit status, or None if it had to be killed after `timeout` (TimeoutStopSec=)."""
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()
            return None

    def stop_timeout(self) -> float:
        return float(self.unit.value("Service", "TimeoutStopSec", "90").rstrip("s"))
