"""Plumbing of the compiled (numba) kernels: argument types, typed records, argument
normalisation, numpy's summation order, and the thread count.

Typed records: each concept's per-member state and its constants are numpy *structured*
records (a ``numpy.dtype`` with named, typed fields, e.g. :data:`~.washout.WASHOUT`), and a
batch is an array of them; the whole chain's state is one nested record per member
(:data:`~.kernels.CORE`), each module's part a field of it. numba passes a record to compiled
code as a pointer and reads its fields (and the arrays inside them) without the reference
counting that arrays and tuples of arrays cost at every call, so the chain can be one set of
small per-concept functions, each taking its own record, and still run at the speed of one
hand-fused loop. :func:`struct` builds a record type, :func:`records` the numba type of an
array of them (any layout: a field of a larger record array is a strided view).

Every kernel is declared with :func:`kernel` (numba's ``njit`` with numpy's error model);
every kernel that Python calls is compiled *eagerly*, at import, for the one signature the
package uses (C-contiguous, writable float64 arrays; read-only for the scenario bank; records),
and cached on disk (``cache=True``): no compile ever happens later in a process, so a first step is
not slow, and a process that sets ``NUMBA_DISABLE_JIT`` after importing the package (some RL
libraries' tests do) does not compile anything under a half-disabled numba. Kernels called
only from other kernels are compiled with their callers.

Caveat of numba's on-disk cache: an entry is invalidated when the *defining* file changes, not
when a kernel it calls (in another module) does. After editing a kernel in a source checkout,
delete the caches (``find envs -name '*.nb[ic]' -delete``); an installed upgrade rewrites every
file and so invalidates them all.

Threads: each batch kernel has a serial and a parallel form (numba's ``prange`` over members);
a :class:`MemberRunner` (one per physics core) runs one of them for each call. Members are
independent and each is computed by the same sequential code, so the results do not depend on
the thread count, the batch size or the runner's choice.

- ``sim.threads: N`` (N > 0), or ``$WASHOUT_GYM_THREADS=N``: a batch of at least
  2 x :data:`MIN_MEMBERS_PER_THREAD` members always runs on up to N threads.
- ``sim.threads: 0``, the default: *adaptive*. The runner times its calls and keeps the cost
  (seconds per member sim step) of each form; it takes the parallel form (on every core the
  process may use) only while that costs less than :data:`PARALLEL_GAIN` of the serial one
  (with a hysteresis), and runs the other form now and then (:data:`PROBE_EVERY`) to notice a
  change of the machine's load. On free cores that is the parallel form (about 2x on two
  cores); when another process takes a core the parallel form stalls at its barrier (numba's
  parallel loop waits for its slowest thread), the runner measures that and falls back to one
  thread, and it returns to threads when the core is free again. Its cost is the probes: one
  call in 8 to one in 256 on the slower form (the rarer, the longer the choice holds). A
  form's cost is the mean of its last :data:`WINDOW` calls without the most costly one (a
  mean, because throughput is one: beside a busy process the parallel form stalls on every
  other call or so, and a median of its calls looks as good as one thread while the mean is
  worse; the most costly call left out, :data:`TRIM_FROM`, so that one stall of the host does
  not send the runner to one thread for tens to hundreds of calls), the choice has a hysteresis
  (:data:`PARALLEL_GAIN`), and a probe confirms the choice (doubling the interval) when, with
  its call, the choice stays as it was and the call was not clearly cheaper
  (:data:`CLEARLY_CHEAPER`). The previous rule (the median of the last 5 calls, one threshold,
  a probe confirming only when 25 % worse) left the parallel form after any burst of three
  stalled calls on free cores and needed 24 calls at twice the cost to come back (at N = 256
  on a quiet machine it ran 93 % of its calls in parallel and gained 1.46x where two threads
  gained 2.01x), and beside a busy process, where the two forms cost about the same, it probed
  every 8th call and flipped with the noise. ``tests/test_core.py`` replays both cases on a
  fake clock.

Why this default (docs/performance.md has the measurements, ``washout-gym benchmark env
--busy 1``): the previous default, every core always, ran at half the speed of one thread (a
quarter with GNU OpenMP's default spinning wait) as soon as one other process was busy on this
2-core machine. The other options measured: the OpenMP layer with a passive wait policy alone
(threads that sleep at a barrier instead of spinning) keeps two threads near one thread's speed
beside one busy process, but still gives nothing there and loses on a machine loaded further;
numba's workqueue layer (no spinning) lost 30 % beside a busy process; deciding once from the
load average at construction follows a one-minute average of a machine whose load changes
while a training run lasts hours; one thread by default gives up the 2x of free cores. The
adaptive runner measures what the threads actually give, now.

numba picks its threading layer (TBB if installed, else OpenMP, else its own workqueue); on
this project's machine GNU OpenMP. This module sets ``$OMP_WAIT_POLICY`` to :data:`WAIT_POLICY`
(passive) unless it is set already, so that idle OpenMP threads sleep instead of spinning on
the cores other processes (and the serial form) need. OpenMP reads it when its library is
loaded, which numba does at its first parallel call, after this module. torch loads a copy of
its own at ``import torch`` (a separate library, numba's is the system one): torch imported
after this module therefore sleeps at its barriers too (the training runs torch on one
thread, where it makes no difference); an ``OMP_WAIT_POLICY`` set by the user is left as it is.

A purely passive wait has its own cost, measured in the fourth round (docs/performance.md): in
this virtual machine waking a sleeping thread takes 70-200 us (the idle virtual CPU is halted
and the host must schedule it again), against 2-5 us for one that is still polling; at N = 256
a parallel step is ~600 us, so the wake alone took a sixth of it and held two threads at
1.5x one. So, unless the user set ``$OMP_WAIT_POLICY`` or ``$GOMP_SPINCOUNT``, this module
also sets ``$GOMP_SPINCOUNT`` to :data:`SPIN_COUNT`: an idle thread polls for 200-400 us (the
gap between two steps of a training or benchmark loop) before it sleeps. The price is paid
where another process wants that core and the threads are fixed (``sim.threads: 2``): the
poll takes the core from it; the adaptive default notices the stalls and runs one thread
there, which does not poll. torch's own OpenMP copy reads the variable too (its threads poll as
long before they sleep; the training runs torch on one thread, which has no pool). Where the
gap between two steps outlasts the poll (SB3 PPO's policy and training between steps, a few
milliseconds), a parallel step pays the wake again, and the adaptive default measures that.

GNU OpenMP is not fork-safe: a process that forks after a parallel
step and steps a large batch in the child should use ``NUMBA_THREADING_LAYER=workqueue``
(which in turn must not be entered by two Python threads at once).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any, TypeAlias

import numba
import numpy as np
from numba import types
from numpy.typing import ArrayLike, NDArray

WAIT_POLICY = "PASSIVE"
"""``$OMP_WAIT_POLICY`` this module sets unless it is set already (module docstring): OpenMP
threads that sleep at a barrier instead of spinning."""

SPIN_COUNT = "10000"
"""``$GOMP_SPINCOUNT`` this module sets where the user set neither it nor ``$OMP_WAIT_POLICY``
(module docstring): an idle GNU OpenMP thread polls this many times (200-400 us measured on
the project's machine) before it sleeps, so that the next parallel step, a few tens to hundreds
of microseconds later, finds it awake."""
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = SPIN_COUNT
os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)  # read when numba loads its OpenMP layer

F8 = numba.float64
B1 = numba.boolean
I8 = numba.int64
A1 = numba.float64[::1]
A2 = numba.float64[:, ::1]
A3 = numba.float64[:, :, ::1]
R2 = types.Array(types.float64, 2, "C", readonly=True)
"""A read-only C-contiguous ``(M, k)`` float64 array (the scenario bank, possibly mapped)."""
F4_2 = numba.float32[:, ::1]
M1 = numba.boolean[::1]
I1 = numba.int64[::1]

Record: TypeAlias = Any
"""A numpy structured record in compiled code (its fields are those of its dtype)."""

THREADS_ENV = "WASHOUT_GYM_THREADS"
"""Environment variable with the default thread count of the batch kernels (0 or unset: all)."""

MIN_MEMBERS_PER_THREAD = 16
"""Below this many members per thread a batch runs on one thread: waking the pool costs more
than the members' work (a few microseconds per member and agent step)."""


def kernel(signature: Any = None, parallel: bool = False) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit`` as every kernel of the package is compiled: cached on disk, eagerly for
    ``signature`` if given, and with numpy's error model (a division by zero gives inf or NaN
    as in numpy instead of a check and an exception on every division); ``parallel`` for the
    ``prange`` drivers."""
    jit: Any = numba.njit
    return jit(signature, cache=True, error_model="numpy", parallel=parallel)


def struct(fields: list[tuple[Any, ...]]) -> np.dtype:
    """A record type (aligned numpy structured dtype) of ``fields`` ``(name, dtype[, shape])``."""
    return np.dtype(fields, align=True)


def records(dtype: np.dtype) -> types.Array:
    """The numba type of a 1-D array of ``dtype`` records, any layout."""
    return types.Array(numba.from_dtype(dtype), 1, "A")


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


def cores() -> int:
    """The number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def threads(requested: int = 0) -> int:
    """The thread count of the batch kernels: ``requested`` if > 0, else
    ``$WASHOUT_GYM_THREADS`` if set and > 0, else :func:`cores`."""
    n = int(requested)
    if n <= 0:
        raw = os.environ.get(THREADS_ENV, "").strip()
        try:
            n = int(raw) if raw else 0
        except ValueError:
            from washout_gym.envs.util.errors import ConfigError

            raise ConfigError(f"${THREADS_ENV} must be a whole number of threads (0: all "
                              f"cores), got {raw!r}") from None
    return cores() if n <= 0 else n


def batch_threads(n_threads: int, batch: int) -> int:
    """Threads worth using for ``batch`` members (:data:`MIN_MEMBERS_PER_THREAD` each), at most
    numba's pool (``NUMBA_NUM_THREADS``)."""
    return max(1, min(n_threads, batch // MIN_MEMBERS_PER_THREAD, pool_size()))


def pool_size() -> int:
    """The size of numba's thread pool (``NUMBA_NUM_THREADS``, by default the cores)."""
    config: Any = numba.config
    return int(config.NUMBA_NUM_THREADS)


PROBE_EVERY = (8, 256)
"""An adaptive :class:`MemberRunner` runs the form it does not prefer once every this many
calls (from the first to the second figure: the interval doubles while probes confirm the
choice, and drops back to the first when one does not), to notice when the other one has
become the faster (the machine's load changed)."""

PARALLEL_GAIN = (0.9, 0.97)
"""Hysteresis of the choice: the serial form gives way to the parallel one when the
parallel form's cost falls below the first fraction of the serial one's, and takes over
again when it rises above the second (a tie goes to one thread, which leaves the other cores
to other processes; on free cores the parallel form costs about 0.5 of the serial one at
N >= 256, so the margin costs nothing there, and beside a busy process, where the two are
within noise of each other, it keeps the choice from flipping with every few calls)."""

CLEARLY_CHEAPER = 0.75
"""A probe whose call costs less than this fraction of the preferred form's mean does not
confirm the choice (:data:`PROBE_EVERY`)."""

WINDOW = 12
"""A form's cost is the mean of its last this many calls, the most costly one left out (a
mean: throughput is one; beside a busy process the parallel form stalls on every other call or
so, and a median of its calls looks as good as one thread while the mean is worse)."""

TRIM_FROM = 4
"""From this many calls on, a form's cost leaves out its most costly call: one stall of the
host (a virtual CPU descheduled for a few milliseconds, several times a parallel step at
N = 256) otherwise lifted the parallel form's mean above the serial one's for the 12 calls it
stayed in the window, and the runner spent tens to hundreds of calls on one thread (its
probes, one call in 8 or rarer, refill the window slowly); two or more stalls in the window,
as beside a busy process, still count (``tests/test_core.py`` replays both on a fake
clock)."""


class MemberRunner:
    """Runs a batch kernel on one thread or spread over several (numba's ``prange``),
    choosing between the two as the module docstring says (``sim.threads``).

    Args:
        requested: ``sim.threads``: > 0 a fixed thread count; 0 the adaptive default
            (``$WASHOUT_GYM_THREADS`` set and > 0 fixes the count instead).
        clock: the timer of the calls [s] (``time.perf_counter``; tests pass their own).

    Attributes:
        threads: the most threads a call may use (:func:`threads` of ``requested``).
        adaptive: whether each call picks between one thread and :attr:`threads` by their
            measured cost (else every large batch runs on :attr:`threads`).
        parallel_calls, calls: how many calls took the parallel form, of how many (batches
            too small for threads are not counted).
        seconds: the wall time [s] of the calls of batches large enough for threads, in
            either form (what ``washout-gym benchmark env`` compares with the whole step's).
    """

    def __init__(self, requested: int = 0,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.threads = threads(requested)
        self._clock = clock
        raw = os.environ.get(THREADS_ENV, "").strip()
        self.adaptive = int(requested) <= 0 and (not raw or int(raw) <= 0)
        self.calls = 0
        self.parallel_calls = 0
        self.seconds = 0.0
        self._recent: tuple[list[float], list[float]] = ([], [])
        self._started = False
        self._every = PROBE_EVERY[0]
        self._since = 0
        self._best = 0

    @property
    def cost(self) -> tuple[float, float]:
        """The serial and the parallel form's cost [s per unit of work]: the mean of their
        last :data:`WINDOW` calls (NaN until measured)."""
        return _mean(self._recent[0]), _mean(self._recent[1])

    def __call__(self, serial: Callable[..., None], parallel: Callable[..., None], args: tuple,
                 batch: int, work: float = 0.0) -> None:
        """``serial(*args)`` or ``parallel(*args, n)``; ``work`` (default ``batch``) scales a
        call's measured time to a cost comparable between calls (e.g. member sim steps)."""
        if batch < 2 * MIN_MEMBERS_PER_THREAD:
            serial(*args)                 # the common single-env case, without more checks
            return
        n = batch_threads(self.threads, batch)
        if n <= 1 or not self.adaptive:
            t0 = self._clock()
            if n <= 1:
                serial(*args)
            else:
                self.calls += 1
                self.parallel_calls += 1
                numba.set_num_threads(n)
                parallel(*args, n)
            self.seconds += self._clock() - t0
            return
        self.calls += 1
        use, probe = self._choice()
        t0 = self._clock()
        if use:
            numba.set_num_threads(n)
            parallel(*args, n)
        else:
            serial(*args)
        elapsed = self._clock() - t0
        self.seconds += elapsed
        spent = elapsed / max(work or batch, 1.0)
        self.parallel_calls += use
        if use and not self._started:
            self._started = True          # a first parallel call starts the pool: not counted
            return
        recent = self._recent[use]
        recent.append(spent)
        if len(recent) > WINDOW:
            del recent[0]
        if probe:
            # a probe confirms the choice when, with its call, the choice stays as it was
            # and the call itself was not clearly cheaper than the preferred form's mean
            # (the load changed: probe often, so that the window follows soon)
            other = _mean(self._recent[1 - use])
            ratio = _mean(self._recent[1]) / _mean(self._recent[0])
            confirms = (ratio >= PARALLEL_GAIN[0] if use else ratio <= PARALLEL_GAIN[1]) \
                and spent >= CLEARLY_CHEAPER * other
            self._every = min(2 * self._every, PROBE_EVERY[1]) if confirms else PROBE_EVERY[0]

    def _choice(self) -> tuple[int, bool]:
        """(1 for the parallel form, 0 for the serial one; whether it is a probe): each form
        until measured, then the cheaper with the hysteresis of :data:`PARALLEL_GAIN`, and
        the other one as :data:`PROBE_EVERY` says."""
        s, p = self._recent
        if len(s) < 2:
            return 0, False
        if len(p) < 2:
            return 1, False
        ratio = _mean(p) / _mean(s)
        if ratio < PARALLEL_GAIN[0] or (self._best and ratio <= PARALLEL_GAIN[1]):
            self._best = 1
        else:
            self._best = 0
        best = self._best
        self._since += 1
        if self._since >= self._every:
            self._since = 0
            return 1 - best, True
        return best, False


def _mean(x: list[float]) -> float:
    """The mean of ``x`` without its largest value (all of them when fewer than
    :data:`TRIM_FROM`; NaN if empty): a form's cost (:data:`WINDOW`)."""
    if len(x) < TRIM_FROM:
        return sum(x) / len(x) if x else float("nan")
    return (sum(x) - max(x)) / (len(x) - 1)


@kernel()
def numpy_sum_row(x: NDArray[np.float64], n: int) -> float:  # pragma: no cover - compiled
    """``x[:n].sum()`` in numpy's order (pairwise summation, as ``np.add.reduce`` does along
    a contiguous axis), so that a compiled reduction is bit-identical to numpy's.

    numpy adds fewer than 8 numbers one by one; 8 to 127 in eight interleaved partial sums,
    combined pairwise, then the remainder one by one. ``n`` must be below 128 (the kernels'
    reductions are over channels and action entries).
    """
    if n < 8:
        res = 0.0
        for i in range(n):
            res += x[i]
        return res
    r0, r1, r2, r3 = x[0], x[1], x[2], x[3]
    r4, r5, r6, r7 = x[4], x[5], x[6], x[7]
    m = n - n % 8
    for i in range(8, m, 8):
        r0 += x[i]
        r1 += x[i + 1]
        r2 += x[i + 2]
        r3 += x[i + 3]
        r4 += x[i + 4]
        r5 += x[i + 5]
        r6 += x[i + 6]
        r7 += x[i + 7]
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(m, n):
        res += x[i]
    return res


@kernel()
def nan_min(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.minimum(a, b)``: the smaller, NaN if either is NaN."""
    if a != a or b != b:
        return np.nan
    return a if a <= b else b
