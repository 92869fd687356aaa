"""Batched discrete-time linear filters whose coefficients may change between steps.

These are the building blocks of the FSAA washout (docs/physics.md §4; seed section 3, Figure 5)
and of the vestibular perception models (docs/physics.md §6).

Batch layout
------------
Every filter runs ``B`` batch members × ``C`` channels of a SISO filter of order ``n``. Inputs
and outputs are ``(B, C)``; the state is ``(B, C, n)`` (see :attr:`TustinFilter.state`);
coefficients are given as scalars, ``(C,)`` or ``(B, C)`` arrays (anything that broadcasts to
``(B, C)``), or for a subset of the batch (``idx``) to ``(len(idx), C)``.

Discretisation (the choice, and why)
------------------------------------
Each filter is written as a continuous state-space model ``x' = A x + b u``, ``y = c·x + d u``
whose states are *physical* signals in the units of the input, chosen so that their meaning
does not depend on the coefficients:

* 1st-order high-pass ``K s/(s + ω)``: ``x`` is the low-frequency part of the input,
  ``x' = ω (u − x)``, ``y = K (u − x)``.
* 2nd-order high-pass ``K s²/(s² + 2ζωs + ω²)``: a second-order tracking loop whose first state
  ``x1`` follows the input and whose second ``x2`` is its (integral-action) rate estimate,
  ``e = u − x1``, ``x1' = 2ζω e + x2``, ``x2' = ω² e``, ``y = K e``. The loop tracks constants
  and ramps without error, so ``x1 = u``, ``x2 = u'`` in steady state whatever ω and ζ are.
* 2nd-order low-pass ``K ω²/(s² + 2ζωs + ω²)``: ``x1`` the low-passed input, ``x2`` its rate,
  ``x1' = x2``, ``x2' = ω² (u − x1) − 2ζω x2``, ``y = K x1``.
* General fixed-coefficient transfer function (perception models): controllable canonical
  form (its coefficients never change, so the states need no physical meaning).

The gain ``K`` acts on the output, never on the input: changing ``K`` rescales the output at
once and does not inject a step into the filter (an input-side gain change would kick a
high-pass and give a false cue). Changing ω or ζ while the input is constant (or, for the
2nd-order high-pass, a ramp) leaves the filter at rest: no transient. In general, after a
change the output is exactly what a filter with the new coefficients and the same physical
state produces (the property the tests check).

The states are advanced by the trapezoidal rule (Tustin / bilinear transform), with the
previous input kept as part of the state::

    x_k = M x_{k-1} + N (u_{k-1} + u_k),    y_k = c·x_k + d u_k,
    M = (I − A h/2)^-1 (I + A h/2),          N = (I − A h/2)^-1 b h/2,   h = dt.

Why Tustin on physical states rather than zero-order-hold: it maps the stable half-plane onto
the unit disc (unconditionally stable for any ω·dt), preserves DC gain and equilibria exactly,
keeps the direct feed-through of the high-passes without delay, and its frequency response is
the continuous one at the pre-warped frequency ``Ω = (2/dt) tan(ω dt/2)``: at dt = 0.01 s the
error is below 0.1 % in frequency up to 10 rad/s, with no phase lag (ZOH would add about half a
sample of lag, 2.9 deg at 10 rad/s). Because ``x_k`` is the continuous state at ``t_k``, a
coefficient change only recomputes ``M, N, c, d``; these are computed in
:meth:`set_coefficients` (closed form for n ≤ 2), never per step. The per-step path is one
compiled per-channel kernel, :func:`filter_step` (numba), which the compiled sim step of the
washout and the perception models calls member by member, channel by channel, and which
:meth:`TustinFilter.step` loops over a batch; the closed-form discretisation is compiled
likewise (:func:`discretise_2`, :func:`discretise_1`), for the washout's parameter changes and
for :meth:`TustinFilter.set_continuous`: one implementation of each.

State and coefficients are one typed record, :class:`FilterBank` (member-major arrays: a
member's numbers are contiguous), which the compiled code takes and advances in place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.physics.jit import A2, A3, F8, I1, I8, c64, kernel

Array = NDArray[np.float64]
IndexLike = int | Sequence[int] | NDArray[np.integer] | NDArray[np.bool_] | slice | None
"""A batch selection: None (all members), an int, int indices, a bool mask ``(B,)`` or a slice."""

__all__ = [
    "ContinuousSS",
    "FilterBank",
    "TustinFilter",
    "high_pass_1",
    "high_pass_2",
    "low_pass_2",
    "pad_order",
    "concat_channels",
    "HighPass1",
    "HighPass2",
    "LowPass2",
    "TransferFunction",
    "batch_index",
    "filter_step",
    "filter2_step",
    "filter3_step",
    "discretise_1",
    "discretise_2",
]


class FilterBank(NamedTuple):
    """Coefficients and state of ``B × C`` SISO filters of order ``n`` (Tustin, module doc).

    coef: ``(B, n² + 2n + 1, C)`` discrete coefficients per member and channel: ``M``
        row-major (``n²`` rows), then ``N`` (n), ``c`` (n), ``d`` (1).
    xu: ``(B, n + 1, C)`` the state ``x_0 .. x_{n-1}`` [physical units of the realisation] and
        the previous input ``u_{k-1}`` [input units]; advanced in place.

    A member's ``(coef[b], xu[b])`` is what the compiled step takes (:func:`filter_step`); a
    record of another module holds its own pair of such fields.
    """

    coef: Array
    xu: Array


@kernel()
def filter_step(coef: Array, xu: Array, ch: int, u: float) -> float:  # pragma: no cover
    """One trapezoidal-rule step of one member's channel ``ch`` with input ``u`` at the new
    time [input units]: ``coef`` ``(n² + 2n + 1, C)``, ``xu`` ``(n + 1, C)`` advanced in place
    (:class:`FilterBank` layout); returns ``y_k = c·x_k + d u_k``. Any order: the chain calls
    the order's own kernel (:func:`filter2_step`, :func:`filter3_step`) directly."""
    n = xu.shape[0] - 1
    if n == 2:
        return filter2_step(coef, xu, ch, u)
    if n == 3:
        return filter3_step(coef, xu, ch, u)
    s = u + xu[n, ch]
    if n == 1:
        y0 = coef[0, ch] * xu[0, ch] + coef[1, ch] * s
        xu[0, ch] = y0
        xu[1, ch] = u
        return coef[2, ch] * y0 + coef[3, ch] * u
    return _filter_step_n(coef, xu, ch, u, s)


@kernel()
def filter2_step(coef: Array, xu: Array, ch: int, u: float) -> float:  # pragma: no cover
    """:func:`filter_step` of a 2nd-order channel (the washout bank, the otoliths)."""
    s = u + xu[2, ch]
    x0, x1 = xu[0, ch], xu[1, ch]
    y0 = coef[0, ch] * x0 + coef[1, ch] * x1 + coef[4, ch] * s
    y1 = coef[2, ch] * x0 + coef[3, ch] * x1 + coef[5, ch] * s
    xu[0, ch] = y0
    xu[1, ch] = y1
    xu[2, ch] = u
    return coef[6, ch] * y0 + coef[7, ch] * y1 + coef[8, ch] * u


@kernel()
def filter3_step(coef: Array, xu: Array, ch: int, u: float) -> float:  # pragma: no cover
    """:func:`filter_step` of a 3rd-order channel (the canals): the general rule of
    :func:`_filter_step_n`, written out."""
    s = u + xu[3, ch]
    x0, x1, x2 = xu[0, ch], xu[1, ch], xu[2, ch]
    y0 = coef[0, ch] * x0 + coef[1, ch] * x1 + coef[2, ch] * x2 + coef[9, ch] * s
    y1 = coef[3, ch] * x0 + coef[4, ch] * x1 + coef[5, ch] * x2 + coef[10, ch] * s
    y2 = coef[6, ch] * x0 + coef[7, ch] * x1 + coef[8, ch] * x2 + coef[11, ch] * s
    xu[0, ch] = y0
    xu[1, ch] = y1
    xu[2, ch] = y2
    xu[3, ch] = u
    return coef[12, ch] * y0 + coef[13, ch] * y1 + coef[14, ch] * y2 + coef[15, ch] * u


@kernel()
def _filter_step_n(coef: Array, xu: Array, ch: int, u: float,
                   s: float) -> float:  # pragma: no cover - compiled
    """:func:`filter_step` for orders above 3 (none in the chain: tests and analysis)."""
    n = xu.shape[0] - 1
    k_n, k_c, k_d = n * n, n * n + n, n * n + 2 * n
    xn = np.empty(n)
    for i in range(n):
        acc = coef[i * n, ch] * xu[0, ch]
        for j in range(1, n):
            acc += coef[i * n + j, ch] * xu[j, ch]
        xn[i] = acc + coef[k_n + i, ch] * s
    acc = coef[k_c, ch] * xn[0]
    for i in range(1, n):
        acc += coef[k_c + i, ch] * xn[i]
    for i in range(n):
        xu[i, ch] = xn[i]
    xu[n, ch] = u
    return acc + coef[k_d, ch] * u


@kernel((A3, A3, A2))
def _step_batch(coef: Array, xu: Array, u: Array) -> Array:  # pragma: no cover - compiled
    nb, nc = u.shape
    y = np.empty((nb, nc))
    for b in range(nb):
        cb, xb = coef[b], xu[b]
        for ch in range(nc):
            y[b, ch] = filter_step(cb, xb, ch, u[b, ch])
    return y


@kernel()
def discretise_2(coef: Array, ch: int, a00: float, a01: float, a10: float, a11: float,
                 b0: float, b1: float, c0: float, c1: float, d: float,
                 h2: float) -> None:  # pragma: no cover - compiled
    """Tustin coefficients of a 2nd-order model ``x' = A x + b u``, ``y = c·x + d u`` into
    channel ``ch`` of one member's ``coef`` ``(9, C)`` (closed form of ``M = P^-1 Q``,
    ``N = P^-1 b h/2``, ``P = I − A h/2``, ``Q = I + A h/2``; ``h2`` = dt/2 [s])."""
    p00, p01 = 1.0 - h2 * a00, -h2 * a01
    p10, p11 = -h2 * a10, 1.0 - h2 * a11
    q00, q01 = 1.0 + h2 * a00, h2 * a01
    q10, q11 = h2 * a10, 1.0 + h2 * a11
    det = p00 * p11 - p01 * p10
    i00, i01, i10, i11 = p11 / det, -p01 / det, -p10 / det, p00 / det
    coef[0, ch] = i00 * q00 + i01 * q10
    coef[1, ch] = i00 * q01 + i01 * q11
    coef[2, ch] = i10 * q00 + i11 * q10
    coef[3, ch] = i10 * q01 + i11 * q11
    coef[4, ch] = h2 * (i00 * b0 + i01 * b1)
    coef[5, ch] = h2 * (i10 * b0 + i11 * b1)
    coef[6, ch] = c0
    coef[7, ch] = c1
    coef[8, ch] = d


@kernel()
def discretise_1(coef: Array, ch: int, a00: float, b0: float, c0: float, d: float,
                 h2: float) -> None:  # pragma: no cover - compiled
    """Tustin coefficients of a 1st-order model into channel ``ch`` of one member's ``coef``
    ``(4, C)`` (:func:`discretise_2`)."""
    p = 1.0 - h2 * a00
    coef[0, ch] = (1.0 + h2 * a00) / p
    coef[1, ch] = h2 * b0 / p
    coef[2, ch] = c0
    coef[3, ch] = d


@kernel((A3, I1, I8, A3, F8))
def _discretise_batch(coef: Array, members: NDArray[np.intp], ch0: int, v: Array,
                      h2: float) -> None:  # pragma: no cover - compiled
    """:func:`discretise_1` / :func:`discretise_2` for ``members`` and channels ``ch0 ..``;
    ``v`` ``(n² + 2n + 1, len(members), nc)``: A row-major, b, c, d per element."""
    n = 2 if v.shape[0] == 9 else 1
    for i in range(members.shape[0]):
        cb = coef[members[i]]
        for j in range(v.shape[2]):
            if n == 2:
                discretise_2(cb, ch0 + j, v[0, i, j], v[1, i, j], v[2, i, j], v[3, i, j],
                             v[4, i, j], v[5, i, j], v[6, i, j], v[7, i, j], v[8, i, j], h2)
            else:
                discretise_1(cb, ch0 + j, v[0, i, j], v[1, i, j], v[2, i, j], v[3, i, j], h2)


def batch_index(idx: IndexLike, batch: int) -> slice | NDArray[np.intp]:
    """Normalise a batch selection: None (all), an int, an int index array or a bool mask."""
    if idx is None:
        return slice(None)
    if isinstance(idx, slice):
        return idx
    a = np.asarray(idx)
    if a.dtype == np.bool_:
        if a.shape != (batch,):
            raise ValueError(f"bool mask must have shape ({batch},), got {a.shape}")
        return np.flatnonzero(a)
    if not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"batch index must be int or bool, got dtype {a.dtype}")
    a = np.atleast_1d(a).astype(np.intp).ravel()
    if a.size and (a.min() < -batch or a.max() >= batch):
        raise ValueError(f"batch index {a.tolist()} out of range for batch {batch}")
    return a


def member_indices(idx: IndexLike, batch: int) -> NDArray[np.intp]:
    """A batch selection as an int64 array of member indices in [0, batch)."""
    sel = batch_index(idx, batch)
    if isinstance(sel, slice):
        return np.arange(batch, dtype=np.int64)[sel]
    return np.ascontiguousarray(sel % batch, dtype=np.int64)


class ContinuousSS(NamedTuple):
    """A continuous SISO state-space model per (batch member, channel).

    ``x' = A x + b u``, ``y = c·x + d u``; ``A`` is an ``n × n`` nested list, ``b`` and ``c``
    lists of ``n``, each entry an array broadcastable to ``(nb, nc)``; ``d`` likewise.
    """

    A: list[list[Array]]
    b: list[Array]
    c: list[Array]
    d: Array


def _check_positive(name: str, *arrays: Array) -> None:
    for a in arrays:
        if not (a > 0).all():
            raise ValueError(f"{name}: omega and zeta must be finite and > 0")


def high_pass_1(gain: ArrayLike, omega: ArrayLike) -> ContinuousSS:
    """``K s / (s + ω)``: state ``x`` = the low-frequency part of the input [input units].

    ``x' = ω (u − x)``, ``y = K (u − x)``. ``gain`` K [-], ``omega`` ω [rad/s] > 0.
    """
    K = np.asarray(gain, dtype=np.float64)
    w = np.asarray(omega, dtype=np.float64)
    _check_positive("high_pass_1", w)
    K = K + 0.0 * w                     # entries share one shape
    w = w + 0.0 * K
    return ContinuousSS([[-w]], [w], [-K], K)


def high_pass_2(gain: ArrayLike, omega: ArrayLike, zeta: ArrayLike) -> ContinuousSS:
    """``K s² / (s² + 2ζωs + ω²)`` as a tracking loop (module docstring).

    States: ``x1`` [input units], the tracked low-frequency input; ``x2`` [input units / s],
    its rate. ``e = u − x1``, ``x1' = 2ζω e + x2``, ``x2' = ω² e``, ``y = K e``.
    """
    K = np.asarray(gain, dtype=np.float64)
    w = np.asarray(omega, dtype=np.float64)
    z = np.asarray(zeta, dtype=np.float64)
    _check_positive("high_pass_2", w, z)
    two_zw, w2 = 2.0 * z * w + 0.0 * K, w * w + 0.0 * K + 0.0 * z
    zero, one = np.zeros_like(w2), np.ones_like(w2)
    two_zw = two_zw + zero
    return ContinuousSS([[-two_zw, one], [-w2, zero]], [two_zw, w2], [-K + zero, zero], K + zero)


def low_pass_2(gain: ArrayLike, omega: ArrayLike, zeta: ArrayLike) -> ContinuousSS:
    """``K ω² / (s² + 2ζωs + ω²)``: ``x1`` the low-passed input [input units], ``x2`` its rate.

    ``x1' = x2``, ``x2' = ω² (u − x1) − 2ζω x2``, ``y = K x1``.
    """
    K = np.asarray(gain, dtype=np.float64)
    w = np.asarray(omega, dtype=np.float64)
    z = np.asarray(zeta, dtype=np.float64)
    _check_positive("low_pass_2", w, z)
    w2 = w * w + 0.0 * K + 0.0 * z
    zero, one = np.zeros_like(w2), np.ones_like(w2)
    return ContinuousSS([[zero, one], [-w2, -2.0 * z * w + zero]], [zero, w2], [K + zero, zero],
                        zero)


def pad_order(ss: ContinuousSS, n: int) -> ContinuousSS:
    """The same transfer function at order ``n``, padded with decoupled dummy states.

    A dummy state has ``x' = −x`` (1 s time constant), no input and no output: it stays at
    zero. Lets sections of different orders share one bank (one set of array operations).
    """
    m = len(ss.b)
    if n < m:
        raise ValueError(f"cannot pad an order-{m} model to order {n}")
    zero = np.zeros_like(np.asarray(ss.d, dtype=np.float64))
    one = zero + 1.0
    A = [list(row) + [zero] * (n - m) for row in ss.A]
    A += [[zero] * k + [-one] + [zero] * (n - k - 1) for k in range(m, n)]
    return ContinuousSS(A, list(ss.b) + [zero] * (n - m), list(ss.c) + [zero] * (n - m), ss.d)


def concat_channels(*models: ContinuousSS) -> ContinuousSS:
    """Models of one order side by side along the channel axis (a filter bank).

    Every entry of every model must already have the full shape ``(nb, nc_i)``.
    """
    n = len(models[0].b)
    if any(len(m.b) != n for m in models):
        raise ValueError("concat_channels needs models of one order")

    def cat(arrs: Sequence[ArrayLike]) -> Array:
        return np.concatenate([np.asarray(a, dtype=np.float64) for a in arrs], axis=-1)

    A = [[cat([m.A[i][j] for m in models]) for j in range(n)] for i in range(n)]
    b = [cat([m.b[i] for m in models]) for i in range(n)]
    c = [cat([m.c[i] for m in models]) for i in range(n)]
    return ContinuousSS(A, b, c, cat([m.d for m in models]))


class TustinFilter:
    """``B × C`` SISO state-space filters of order ``n``, trapezoidal-rule (Tustin) stepping.

    The general engine: any realisation of order ``n`` per (member, channel), set with
    :meth:`set_continuous` (channel groups may hold different section types: a filter bank).
    Units: whatever the input is in; states as documented by the realisation; ``dt`` [s].

    Attributes:
        bank: the :class:`FilterBank` record (coefficients and state, updated in place).
    """

    def __init__(self, batch: int, channels: int, order: int, dt: float) -> None:
        if batch < 1 or channels < 1 or order < 1:
            raise ValueError(f"batch, channels, order must be >= 1, got {batch, channels, order}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        self.batch = int(batch)
        self.channels = int(channels)
        self.order = int(order)
        self.dt = float(dt)
        n = self.order
        self._shape = (self.batch, self.channels)
        self.bank = FilterBank(np.zeros((self.batch, n * n + 2 * n + 1, self.channels)),
                               np.zeros((self.batch, n + 1, self.channels)))

    # -- coefficients --------------------------------------------------------------------------

    @property
    def M(self) -> Array:
        """``(B, C, n, n)`` a copy of the discrete state matrices."""
        n = self.order
        m = self.bank.coef[:, :n * n].reshape(self.batch, n, n, self.channels)
        return np.moveaxis(m, -1, 1).copy()

    @property
    def N(self) -> Array:
        """``(B, C, n)`` a copy of the discrete input vectors (times ``u_{k-1} + u_k``)."""
        n = self.order
        return np.moveaxis(self.bank.coef[:, n * n:n * n + n], -1, 1).copy()

    @property
    def c(self) -> Array:
        """``(B, C, n)`` a copy of the output vectors."""
        n = self.order
        return np.moveaxis(self.bank.coef[:, n * n + n:n * n + 2 * n], -1, 1).copy()

    @property
    def d(self) -> Array:
        """``(B, C)`` a copy of the feed-through."""
        n = self.order
        return self.bank.coef[:, n * n + 2 * n].copy()

    def _broadcast(self, sel: slice | NDArray[np.intp], channels: slice,
                   *values: ArrayLike) -> list[Array]:
        nb = len(range(self.batch)[sel]) if isinstance(sel, slice) else len(sel)
        nc = len(range(self.channels)[channels])
        out = []
        for v in values:
            a = np.asarray(v, dtype=np.float64)
            if a.shape != (nb, nc):
                try:
                    a = np.broadcast_to(a, (nb, nc))
                except ValueError:
                    raise ValueError(f"coefficient of shape {a.shape} does not broadcast to "
                                     f"({nb}, {nc})") from None
            out.append(a)
        return out

    def set_continuous(self, ss: ContinuousSS, idx: IndexLike = None,
                       channels: slice = slice(None)) -> None:
        """Discretise ``ss`` (order :attr:`order`) for members ``idx`` and a channel slice.

        The state carries over unchanged: only the discrete matrices are recomputed (here,
        never in :meth:`step`). Closed form for n ≤ 2 (compiled, :func:`discretise_2`),
        ``numpy.linalg.solve`` above. Raises ValueError (and changes nothing) if a coefficient
        is not finite.
        """
        n = self.order
        if len(ss.b) != n or len(ss.A) != n or len(ss.c) != n:
            raise ValueError(f"model of order {len(ss.b)} given to a filter of order {n}")
        members = member_indices(idx, self.batch)
        nb = members.shape[0]
        chs = np.arange(self.channels)[channels]
        nc = chs.shape[0]
        vals = [np.asarray(v, dtype=np.float64) for row in ss.A for v in row]
        vals += [np.asarray(v, dtype=np.float64) for v in (*ss.b, *ss.c, ss.d)]
        # One check for all: a sum is finite only if every term is (coefficients are O(1)),
        # and its shape shows whether every entry broadcasts to (nb, nc).
        total = sum(vals[1:], vals[0])
        if np.broadcast_shapes(total.shape, (nb, nc)) != (nb, nc):
            raise ValueError(f"coefficients of shape {total.shape} do not broadcast to "
                             f"({nb}, {nc})")
        if not np.isfinite(total).all():
            raise ValueError("filter coefficients must be finite")
        if nc == 0 or nb == 0:
            return
        if n <= 2 and np.array_equal(chs, np.arange(chs[0], chs[0] + nc)):
            v = np.ascontiguousarray(np.stack([np.broadcast_to(x, (nb, nc)) for x in vals]))
            _discretise_batch(self.bank.coef, members, int(chs[0]), v, 0.5 * self.dt)
            return
        self._set_general(vals, members, chs)

    def _set_general(self, vals: list[Array], members: NDArray[np.intp],
                     chs: NDArray[np.intp]) -> None:
        """:meth:`set_continuous` by ``numpy.linalg.solve`` (orders above 2)."""
        n = self.order
        nb, nc = members.shape[0], chs.shape[0]
        full = (nb, nc)
        A = [[np.broadcast_to(vals[i * n + j], full) for j in range(n)] for i in range(n)]
        b = [np.broadcast_to(x, full) for x in vals[n * n:n * n + n]]
        Am = np.moveaxis(np.array(A), (0, 1), (-2, -1))                   # (nb, nc, n, n)
        bm = np.moveaxis(np.array(b), 0, -1)[..., None]                   # (nb, nc, n, 1)
        h2 = 0.5 * self.dt
        eye = np.eye(n)
        P = eye - h2 * Am
        M = np.linalg.solve(P, eye + h2 * Am)
        N = np.linalg.solve(P, h2 * bm)[..., 0]
        ix = (members[:, None], slice(None), chs[None, :])
        blocks = [M.reshape(nb, nc, n * n), N,
                  np.moveaxis(np.array([np.broadcast_to(x, full)
                                        for x in vals[n * n + n:n * n + 2 * n]]), 0, -1),
                  np.broadcast_to(vals[-1], full)[..., None]]
        coef = np.concatenate(blocks, axis=-1)                           # (nb, nc, K)
        self.bank.coef[ix[0], :, ix[2]] = coef

    # -- state ---------------------------------------------------------------------------------

    @property
    def state(self) -> Array:
        """A copy of the state ``(B, C, n)`` (physical states of the realisation)."""
        return np.moveaxis(self.bank.xu[:, :self.order], 1, -1).copy()

    @property
    def u_prev(self) -> Array:
        """A copy of the previous input ``(B, C)`` (part of the trapezoidal-rule state)."""
        return self.bank.xu[:, self.order].copy()

    def set_state(self, x: ArrayLike, u_prev: ArrayLike) -> None:
        """Overwrite the state: ``x`` broadcastable to ``(B, C, n)``, ``u_prev`` to ``(B, C)``."""
        xs = np.broadcast_to(np.asarray(x, dtype=np.float64), (*self._shape, self.order))
        self.bank.xu[:, :self.order] = np.moveaxis(xs, -1, 1)
        self.bank.xu[:, self.order] = np.broadcast_to(np.asarray(u_prev, dtype=np.float64),
                                                      self._shape)

    def reset(self, idx: IndexLike = None, u0: ArrayLike | None = None) -> None:
        """Reset batch members ``idx`` (None = all; int, int index array or bool mask).

        Without ``u0`` the state is zeroed. With ``u0`` (broadcastable to ``(len(idx), C)``,
        units of the input) the filter is put in its steady state for the constant input
        ``u0``, so that holding ``u0`` gives the DC output at once (initialisation at trim).
        """
        sel = batch_index(idx, self.batch)
        if u0 is None:
            self.bank.xu[sel] = 0.0
            return
        (u,) = self._broadcast(sel, slice(None), u0)
        # Equilibrium of x = M x + 2 N u: x = (I - M)^-1 2 N u, the continuous DC state.
        n = self.order
        coef = self.bank.coef[sel]                                    # (nb, K, C)
        M = np.moveaxis(coef[:, :n * n].reshape(len(coef), n, n, self.channels), -1, 1)
        N = np.moveaxis(coef[:, n * n:n * n + n], -1, 1)
        xs = np.linalg.solve(np.eye(self.order) - M, (2.0 * N * u[..., None])[..., None])
        self.bank.xu[sel, :self.order] = np.moveaxis(xs[..., 0], -1, 1)
        self.bank.xu[sel, self.order] = u

    # -- stepping ------------------------------------------------------------------------------

    def step(self, u: ArrayLike) -> Array:
        """Advance one step with input ``u`` ``(B, C)`` (at the new time); return ``y`` ``(B, C)``.

        ``u`` is copied (the filter keeps its values as the previous input); ``y`` is a new
        array. Compiled: :func:`filter_step`.
        """
        uc = c64(u)
        if uc.shape != self._shape:
            raise ValueError(f"input must have shape {self._shape}, got {uc.shape}")
        return _step_batch(self.bank.coef, self.bank.xu, uc)

    # -- analysis ------------------------------------------------------------------------------

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """The discrete transfer function at ``z = exp(j ω dt)``, from the discrete matrices.

        ``H(z) = c (z I − M)^-1 N (z + 1) + d``. ``omega`` [rad/s] ``(W,)``; returns
        ``(B, C, W)`` complex.
        """
        w = np.atleast_1d(np.asarray(omega, dtype=np.float64))
        z = np.exp(1j * w * self.dt)                                 # (W,)
        M, N, c = self.M, self.N, self.c                             # (B, C, n, n), (B, C, n)
        eye = np.eye(self.order)
        Zi = z[:, None, None, None, None] * eye - M[None]            # (W, B, C, n, n)
        rhs = (N[None] * (z + 1.0)[:, None, None, None])[..., None]
        X = np.linalg.solve(Zi, rhs)[..., 0]                         # (W, B, C, n)
        H = np.einsum("bcn,wbcn->wbc", c, X) + self.d[None]
        return np.moveaxis(H, 0, -1)


class HighPass1(TustinFilter):
    """First-order high-pass ``K s / (s + ω)`` (docs/physics.md §4, rotational channels).

    State ``x`` [input units], the low-frequency part of the input; see :func:`high_pass_1`.
    ``gain`` K [-], ``omega`` ω [rad/s] > 0.
    """

    def __init__(self, batch: int, channels: int, dt: float, gain: ArrayLike = 1.0,
                 omega: ArrayLike = 1.0) -> None:
        super().__init__(batch, channels, 1, dt)
        self.set_coefficients(gain, omega)

    def set_coefficients(self, gain: ArrayLike, omega: ArrayLike, idx: IndexLike = None) -> None:
        """Set K, ω (broadcastable to ``(len(idx), C)``) for members ``idx``; state carries over."""
        self.set_continuous(high_pass_1(gain, omega), idx)


class HighPass2(TustinFilter):
    """Second-order high-pass ``K s² / (s² + 2ζωs + ω²)`` (docs/physics.md §4, translational).

    Tracking-loop realisation, :func:`high_pass_2`: ``x1`` [input units], ``x2`` [input/s].
    ``gain`` K [-], ``omega`` ω [rad/s] > 0, ``zeta`` ζ [-] > 0.
    """

    def __init__(self, batch: int, channels: int, dt: float, gain: ArrayLike = 1.0,
                 omega: ArrayLike = 1.0, zeta: ArrayLike = 0.7) -> None:
        super().__init__(batch, channels, 2, dt)
        self.set_coefficients(gain, omega, zeta)

    def set_coefficients(self, gain: ArrayLike, omega: ArrayLike, zeta: ArrayLike,
                         idx: IndexLike = None) -> None:
        """Set K, ω, ζ for members ``idx`` (None = all); the state carries over."""
        self.set_continuous(high_pass_2(gain, omega, zeta), idx)


class LowPass2(TustinFilter):
    """Second-order low-pass ``K ω² / (s² + 2ζωs + ω²)`` (docs/physics.md §4, residual tilt).

    :func:`low_pass_2`: ``x1`` the low-passed input [input units], ``x2`` its rate.
    ``gain`` K [-], ``omega`` ω [rad/s] > 0, ``zeta`` ζ [-] > 0.
    """

    def __init__(self, batch: int, channels: int, dt: float, gain: ArrayLike = 1.0,
                 omega: ArrayLike = 1.0, zeta: ArrayLike = 1.0) -> None:
        super().__init__(batch, channels, 2, dt)
        self.set_coefficients(gain, omega, zeta)

    def set_coefficients(self, gain: ArrayLike, omega: ArrayLike, zeta: ArrayLike,
                         idx: IndexLike = None) -> None:
        """Set K, ω, ζ for members ``idx`` (None = all); the state carries over."""
        self.set_continuous(low_pass_2(gain, omega, zeta), idx)


class TransferFunction(TustinFilter):
    """Fixed-coefficient proper SISO transfer function per channel, ``num(s) / den(s)``.

    ``num``, ``den``: polynomial coefficients in ``s``, highest power first (numpy
    convention), shape ``(m+1,)`` / ``(n+1,)`` shared by all channels or ``(C, m+1)`` /
    ``(C, n+1)`` per channel; ``m ≤ n``, ``n ≥ 1``. Realised in controllable canonical form
    (state ``x_i`` = the ``(i-1)``-th derivative of ``u / den(s)``), discretised as the module
    docstring says. Used for the vestibular models (docs/physics.md §6).
    """

    def __init__(self, batch: int, channels: int, dt: float, num: ArrayLike,
                 den: ArrayLike) -> None:
        nm = np.atleast_2d(np.asarray(num, dtype=np.float64))
        dn = np.atleast_2d(np.asarray(den, dtype=np.float64))
        n = dn.shape[1] - 1
        if n < 1 or nm.shape[1] - 1 > n:
            raise ValueError(f"need a proper transfer function of order >= 1; got numerator "
                             f"degree {nm.shape[1] - 1}, denominator degree {n}")
        if np.any(dn[:, 0] == 0) or not (np.all(np.isfinite(nm)) and np.all(np.isfinite(dn))):
            raise ValueError("denominator leading coefficient must be non-zero; all finite")
        if nm.shape[0] not in (1, channels) or dn.shape[0] not in (1, channels):
            raise ValueError(f"num/den must have 1 or {channels} rows")
        nm = np.broadcast_to(nm, (channels, nm.shape[1]))
        dn = np.broadcast_to(dn, (channels, n + 1))
        super().__init__(batch, channels, n, dt)
        self.num, self.den = nm.copy(), dn.copy()
        a = dn / dn[:, :1]                                  # (C, n+1), monic
        bn = np.zeros((channels, n + 1))
        bn[:, n + 1 - nm.shape[1]:] = nm / dn[:, :1]
        zero, one = np.zeros(channels), np.ones(channels)
        A = [[zero] * n for _ in range(n)]
        for i in range(n - 1):
            A[i][i + 1] = one
        A[n - 1] = [-a[:, n - j] for j in range(n)]
        b = [zero] * (n - 1) + [one]
        c = [bn[:, n - j] - a[:, n - j] * bn[:, 0] for j in range(n)]
        self.set_continuous(ContinuousSS(A, b, c, bn[:, 0]))

    def continuous_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """The continuous transfer function at ``s = jω`` [rad/s]: ``(C, W)`` complex."""
        s = 1j * np.atleast_1d(np.asarray(omega, dtype=np.float64))
        return np.array([np.polyval(nc, s) / np.polyval(dc, s)
                         for nc, dc in zip(self.num, self.den)])
