"""Exec a service's argv with the two process settings of its unit that setpriv cannot make:

    python unit_launch.py --umask 0027 [--memory-deny-write-execute] -- ARGV...

UMask= is the file mode mask; MemoryDenyWriteExecute= becomes the kernel's PR_SET_MDWE
(Linux 6.3+): the same refusal systemd's seccomp filter makes, no memory both writable and
executable and none made executable later, kept across exec. Runs with the standard library
only (python -I -S), as the service user, just before the service itself."""

from __future__ import annotations

import ctypes
import errno
import os
import sys

PR_SET_MDWE, PR_MDWE_REFUSE_EXEC_GAIN = 65, 1


def main(argv: list[str]) -> int:
    split = argv.index("--")
    options, command = argv[:split], argv[split + 1:]
    if "--umask" in options:
        os.umask(int(options[options.index("--umask") + 1], 8))
    if "--memory-deny-write-execute" in options:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_MDWE, PR_MDWE_REFUSE_EXEC_GAIN, 0, 0, 0) != 0:
            error = ctypes.get_errno()
            if error != errno.EINVAL:
                print(f"unit_launch: PR_SET_MDWE: {os.strerror(error)}", file=sys.stderr)
                return 126
            # A kernel before 6.3 has no PR_SET_MDWE: the unit's setting goes untried here.
            print("unit_launch: this kernel has no PR_SET_MDWE; MemoryDenyWriteExecute not applied", file=sys.stderr)
    os.execv(command[0], command)
    return 127  # not reached


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
