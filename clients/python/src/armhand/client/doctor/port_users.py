"""Who has a serial port open, so the doctor never probes a port a device server is using:
its query would land in the middle of the server's exchange and be read as a garbled
answer by one of them.

Linux shows every process's open files under /proc/<pid>/fd, but only the user's own (all of
them to root). A device server of another user (the lab's `armhand` service user) stays
hidden there; its command line is still visible, and names its port when it was started
with --port. A pseudo-terminal's own device side (the simulator holding its master end) is
not a user of it."""

from __future__ import annotations

import contextlib
import itertools
import os
import pwd
import stat
from dataclasses import dataclass, field

__all__ = ["Holder", "PortUse", "scan"]

_PTY_SLAVE_MAJOR = 136  # UNIX98_PTY_SLAVE_MAJOR; the 7 majors after it continue the numbering
_PTY_MAJORS = range(136, 144)
_MASTER_LINKS = ("/dev/ptmx", "/dev/pts/ptmx")
_SERVER_ROLES = ("arm", "hand")


@dataclass(frozen=True)
class Holder:
    pid: int
    user: str
    command: str

    def __str__(self) -> str:
        return f"pid {self.pid}, user {self.user}: {self.command}"


@dataclass
class PortUse:
    # device number -> processes with that device open (the doctor itself left out)
    open_by: dict[int, list[Holder]] = field(default_factory=dict)
    # pty index -> pids holding its master end
    masters: dict[int, set[int]] = field(default_factory=dict)
    # device servers whose open files are hidden from us, with the port on their command line
    hidden: list[tuple[Holder, str | None]] = field(default_factory=list)

    def users_of(self, real_path: str) -> list[Holder]:
        """Processes that have the port open, and hidden device servers started on it."""
        try:
            info = os.stat(real_path)
        except OSError:
            return []
        device = info.st_rdev
        users = list(self.open_by.get(device, []))
        if stat.S_ISCHR(info.st_mode) and os.major(device) in _PTY_MAJORS:
            index = (os.major(device) - _PTY_SLAVE_MAJOR) * 256 + os.minor(device)
            device_side = self.masters.get(index, set())
            users = [u for u in users if u.pid not in device_side]
        for holder, port in self.hidden:
            if port is not None and os.path.realpath(port) == real_path:
                users.append(holder)
        return users

    @property
    def hidden_unknown(self) -> list[Holder]:
        """Hidden device servers whose port the doctor cannot tell (started with --config)."""
        return [holder for holder, port in self.hidden if port is None]


def scan() -> PortUse:
    use = PortUse()
    me = os.getpid()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == me:
            continue
        pid = int(entry)
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except PermissionError:
            _note_hidden(use, pid)
            continue
        except OSError:  # gone meanwhile
            continue
        holder: Holder | None = None
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if not target.startswith("/dev/"):
                continue  # files, sockets, pipes: not a port
            if target in _MASTER_LINKS:
                index = _tty_index(pid, fd)
                if index is not None:
                    use.masters.setdefault(index, set()).add(pid)
                continue
            try:
                info = os.stat(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if stat.S_ISCHR(info.st_mode):
                holder = holder or _holder(pid)
                users = use.open_by.setdefault(info.st_rdev, [])
                if holder not in users:
                    users.append(holder)
    return use


def _tty_index(pid: int, fd: str) -> int | None:
    with contextlib.suppress(OSError, ValueError), open(f"/proc/{pid}/fdinfo/{fd}") as info:
        for line in info:
            if line.startswith("tty-index:"):
                return int(line.split(":", 1)[1])
    return None


def _argv(pid: int) -> list[str]:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return [part.decode(errors="replace") for part in f.read().split(b"\0") if part]
    except OSError:
        return []


def _holder(pid: int) -> Holder:
    try:
        user = pwd.getpwuid(os.stat(f"/proc/{pid}").st_uid).pw_name
    except (OSError, KeyError):
        user = "?"
    return Holder(pid, user, _command(_argv(pid)) or "?")


def _command(argv: list[str]) -> str:
    """An armhand command line as a user would type it; others by program name."""
    for i, part in enumerate(argv):
        if part == "armhand.client.cli.main" or os.path.basename(part) == "armhand":
            return " ".join(["armhand", *argv[i + 1 :]])[:120]
    return " ".join([os.path.basename(argv[0]), *argv[1:]])[:120] if argv else ""


def _note_hidden(use: PortUse, pid: int) -> None:
    argv = _argv(pid)
    command = _command(argv)
    words = command.split()
    if not words or words[0] != "armhand":
        return
    serving = any(a == "serve" and b in _SERVER_ROLES for a, b in itertools.pairwise(words))
    if not serving:
        return
    port = next((b for a, b in itertools.pairwise(argv) if a == "--port"), None)
    port = port or next((a.split("=", 1)[1] for a in argv if a.startswith("--port=")), None)
    use.hidden.append((_holder(pid), port))
