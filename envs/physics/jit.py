"""Plumbing of the compiled (numba) kernels: argument types and argument normalisation.

Every kernel that Python calls is compiled *eagerly*, at import, for the one signature the
package uses (C-contiguous, writable float64 arrays), and cached on disk (``cache=True``): no
compile ever happens later in a process, so a first step is not slow, and a process that sets
``NUMBA_DISABLE_JIT`` after importing the package (some RL libraries' tests do) does not
compile anything under a half-disabled numba. Kernels called only from other kernels are
compiled with their callers.

Caveat of numba's on-disk cache: an entry is invalidated when the *defining* file changes, not
when a kernel it calls (in another module) does. After editing a kernel in a source checkout,
delete the caches (``find envs -name '*.nb[ic]' -delete``); an installed upgrade rewrites every
file and so invalidates them all.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

F8 = numba.float64
B1 = numba.boolean
I8 = numba.int64
A1 = numba.float64[::1]
A2 = numba.float64[:, ::1]
A3 = numba.float64[:, :, ::1]
M1 = numba.boolean[::1]


def c64(a: ArrayLike) -> NDArray[np.float64]:
    """``a`` as a C-contiguous, writable float64 array (the kernels' argument type); no copy
    when it already is one."""
    if (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous
            and a.flags.writeable):
        return a
    return np.array(a, dtype=np.float64, order="C")


def cbool(a: ArrayLike) -> NDArray[np.bool_]:
    """``a`` as a C-contiguous, writable bool array; no copy when it already is one."""
    if (isinstance(a, np.ndarray) and a.dtype == np.bool_ and a.flags.c_contiguous
            and a.flags.writeable):
        return a
    return np.array(a, dtype=np.bool_, order="C")
