"""Stand-ins for numba's decorators in the plain (uncompiled) copies of the kernel modules
(see _plain_kernels): ``@njit`` and ``@njit(...)`` leave the function as it is, ``prange``
is ``range``."""

from __future__ import annotations


def njit(*args, **options):
    if len(args) == 1 and callable(args[0]) and not options:
        return args[0]
    return lambda function: function


prange = range
