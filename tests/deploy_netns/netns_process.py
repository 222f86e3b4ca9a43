"""Processes inside the namespace hosts: long-running ones whose output lines are kept with
the monotonic time they arrived, and one-shot commands with a hard timeout. Each runs in its
own process group, so a hung program (and anything it spawned) is killed at teardown."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable

_PR_SET_PDEATHSIG = 1
_libc = ctypes.CDLL(None, use_errno=True)


def _die_with_parent() -> None:
    """In the child before exec: SIGKILL it if the test run dies. The children have their own
    process groups (for teardown), so without this a killed pytest would leave routers and
    simulators running in leaked namespaces. `ip netns exec` execs in place and keeps it."""
    _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _kill_group(process: subprocess.Popen, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, sig)


class HostProcess:
    """A program running in a host; `lines` is [(monotonic time, line)] of its stdout+stderr."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str] | None = None) -> None:
        self.name = name
        self.argv = argv
        self.process = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            env=env,
            preexec_fn=_die_with_parent,
        )
        self.lines: list[tuple[float, str]] = []
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, name=f"read {name}", daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int:
        return self.process.pid

    def _read(self) -> None:
        for line in self.process.stdout:
            with self._changed:
                self.lines.append((time.monotonic(), line.rstrip("\n")))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    def wait_for(self, predicate: Callable[[str], bool], timeout: float, start: int = 0) -> tuple[int, float, str]:
        """The first line from index `start` on that satisfies `predicate`: (index, time, line)."""
        deadline = time.monotonic() + timeout
        with self._changed:
            index = start
            while True:
                while index < len(self.lines):
                    t, line = self.lines[index]
                    if predicate(line):
                        return index, t, line
                    index += 1
                if self.process.poll() is not None and not self._reader.is_alive():
                    raise RuntimeError(f"{self.name} exited with {self.process.returncode}:\n{self.tail()}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"{self.name}: no matching line within {timeout} s:\n{self.tail()}")
                self._changed.wait(min(left, 0.2))

    def tail(self, n: int = 30) -> str:
        with self._changed:
            return "\n".join(line for _, line in self.lines[-n:])

    def alive(self) -> bool:
        return self.process.poll() is None

    def kill(self) -> None:
        """SIGKILL, the way a crash or the OOM killer ends a program: nothing is closed cleanly."""
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self, timeout: float = 8.0) -> int:
        if self.process.poll() is None:
            _kill_group(self.process, signal.SIGTERM)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=timeout)
        _kill_group(self.process, signal.SIGKILL)  # whatever it left behind in its group
        self.process.wait(timeout=10)
        self._reader.join(timeout=5)
        return self.process.returncode


def run_once(argv: list[str], timeout: float, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run to completion; on timeout kill the whole group and raise TimeoutError with its output."""
    process = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True, env=env, preexec_fn=_die_with_parent)
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill_group(process, signal.SIGKILL)
        out, err = process.communicate()
        raise TimeoutError(f"{' '.join(argv)} did not finish within {timeout} s:\n{out}\n{err}") from None
    return subprocess.CompletedProcess(argv, process.returncode, out, err)
