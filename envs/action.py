"""The action: which washout parameters the agent sets, their ranges, the map from an action in
[-1, 1] to parameters, the validation of what an agent sends, and the action space.

An env config's ``action:`` mapping exposes some of the washout parameters
(:data:`~washout_gym.envs.config.PARAM_NAMES`), each with a range ``[low, high]`` containing
the reference value (docs/physics.md §8). The map is *residual* around the reference drive:
``a = 0`` gives exactly the reference value, ``a = -1`` / ``+1`` the low / high end,
piecewise linearly in the parameter or (``log``) in its logarithm (frequencies); the
parameters not exposed keep their reference values. :class:`ActionMap` applies it to a batch
at once.

Validation (:meth:`ActionMap.validate`): an action must be a real array of the right shape with
finite entries (else :class:`~washout_gym.envs.util.errors.ActionError` naming what is wrong and
what is allowed); entries outside [-1, 1] are clipped and counted. It is one compiled call, which
also reports which members' actions changed since the last step, so that the parameter map (and the
washout's discretisation in the env's compiled step) runs only for those: the linear part is
compiled (:func:`map_actions`), the exponential of the log-scale entries stays numpy's
(``np.exp``), so parameters are bit-identical to :meth:`ActionParameter.to_value`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from washout_gym.envs.config.action import MAX_ACTIONS, ActionParameter
from washout_gym.envs.physics.jit import A2, B1, F4_2, I1, M1, Record, kernel, records, struct
from washout_gym.envs.util.errors import ActionError

if TYPE_CHECKING:
    from washout_gym.envs.config.env import ActionBank, EnvConfig
    from washout_gym.envs.config.washout import WashoutParams

Array = NDArray[np.float64]

__all__ = ["ActionParameter", "ActionMap", "action_to_params", "BankActions", "MotionActions",
           "ACTION_MAP", "MAX_ACTIONS", "action_space", "map_actions", "params_of"]

def action_space(n: int) -> spaces.Box:
    """``Box(-1, 1, (n,), float32)``: one entry per exposed parameter."""
    return spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)


ACTION_MAP = struct([("reference", np.float64, (MAX_ACTIONS,)),
                     ("param_index", np.int64, (MAX_ACTIONS,)),
                     ("log", np.uint8, (MAX_ACTIONS,)), ("log_col", np.int64, (MAX_ACTIONS,)),
                     ("ref", np.float64, (MAX_ACTIONS,)), ("down", np.float64, (MAX_ACTIONS,)),
                     ("up", np.float64, (MAX_ACTIONS,)), ("size", np.int64),
                     ("n_params", np.int64)])
"""An :class:`ActionMap` as the compiled code takes it (record type; d = ``size`` exposed
parameters, P = ``n_params``). reference: the reference parameter vector (first P entries).
param_index: each entry's position in the parameter vector. log: 1 for log-scale entries. log_col:
each log entry's column in the pre-exponential array (-1 for linear ones). ref, down, up: the
reference and the spans ``ref - low``, ``high - ref`` in the mapping's space."""

_MAPS = records(ACTION_MAP)


@kernel()
def map_actions(am: Record, a: Array, lin: Array, pre: Array,
                b: int) -> None:  # pragma: no cover - compiled
    """Member ``b``'s actions ``a[b]`` ``(d,)`` in the mapping's space: linear entries'
    values into ``lin[b, j]``, log entries' (before ``exp``) into ``pre[b, log_col[j]]``."""
    for j in range(am.size):
        x = a[b, j]
        v = am.ref[j] + (x * am.down[j] if x < 0.0 else x * am.up[j])
        if am.log[j]:
            pre[b, am.log_col[j]] = v
        else:
            lin[b, j] = v


@kernel()
def params_of(am: Record, lin: Array, pre: Array, out: Array) -> None:  # pragma: no cover
    """One member's full parameter vector into ``out`` ``(P,)``: the reference with the
    exposed entries from ``lin`` (linear) and ``pre`` (log entries, exponentiated)."""
    for i in range(am.n_params):
        out[i] = am.reference[i]
    for j in range(am.size):
        out[am.param_index[j]] = pre[am.log_col[j]] if am.log[j] else lin[j]


@kernel()
def map_changed(am: Record, a: Array, changed: NDArray[np.bool_], lin: Array,
                pre: Array) -> None:  # pragma: no cover - compiled
    """:func:`map_actions` of every member ``b`` with ``changed[b]``, entry by entry over the
    members (the same arithmetic per value): the entry's constants stay in registers and
    the sign of ``x`` picks a span without a branch, where the member-wise loop reloaded
    them for every value and mispredicted every other random sign."""
    for j in range(am.size):
        ref, down, up = am.ref[j], am.down[j], am.up[j]
        col = am.log_col[j]
        if am.log[j]:
            for b in range(a.shape[0]):
                if changed[b]:
                    x = a[b, j]
                    pre[b, col] = ref + x * (down if x < 0.0 else up)
        else:
            for b in range(a.shape[0]):
                if changed[b]:
                    x = a[b, j]
                    lin[b, j] = ref + x * (down if x < 0.0 else up)


def _validate_kernel(dtype: numba.types.Type) -> Any:
    @kernel((dtype, A2, numba.float64[:, :], I1, M1, B1, _MAPS, A2, A2))
    def validate(a_in: Array, out: Array, prev: Array, clipped: NDArray[np.int64],
                 changed: NDArray[np.bool_], all_changed: bool, am: np.ndarray, lin: Array,
                 pre: Array) -> int:  # pragma: no cover - compiled
        """Clip ``a_in`` into ``out`` (float64), count clipped entries per member, flag the
        members whose action differs from ``prev`` (all if ``all_changed``) and map theirs
        (:func:`map_actions`, as :func:`map_changed`). Returns the number of non-finite
        entries (nothing is mapped then)."""
        bad = 0
        for b in range(a_in.shape[0]):
            n = 0
            diff = all_changed
            for j in range(a_in.shape[1]):
                x = float(a_in[b, j])
                if not np.isfinite(x):
                    bad += 1
                    continue
                if x < -1.0 or x > 1.0:
                    n += 1
                    x = min(max(x, -1.0), 1.0)
                out[b, j] = x
                diff = diff or x != prev[b, j]
            clipped[b] = n
            changed[b] = diff
        if bad:
            return bad
        map_changed(am[0], out, changed, lin, pre)
        return 0

    return validate


_VALIDATE = {np.dtype(np.float32): _validate_kernel(F4_2),
             np.dtype(np.float64): _validate_kernel(A2)}


class Validated(NamedTuple):
    """A validated batch of actions: ``action`` ``(B, d)`` float64 in [-1, 1] (clipped);
    ``clipped`` ``(B,)`` entries clipped per member; ``changed`` ``(B,)`` members whose action
    differs from the one in force; ``lin``, ``pre`` ``(B, d)``, ``(B, n_log)`` the changed
    members' mapped values (:func:`map_actions`; ``pre`` exponentiated)."""

    action: Array
    clipped: NDArray[np.int64]
    changed: NDArray[np.bool_]
    lin: Array
    pre: Array
    motion: Array | None = None
    """``(B, 6)`` the motion-command targets in SI (an env with a ``motion_command`` mode:
    :class:`MotionActions`), else None."""


class ActionMap:
    """The exposed parameters of an env config as one vectorised map (module docstring).

    Args:
        params: the exposed parameters, in action order.
        reference: the reference set (``a = 0``; the values of the parameters not exposed).
    """

    def __init__(self, params: Sequence[ActionParameter], reference: WashoutParams) -> None:
        from washout_gym.envs.config.washout import PARAM_INDEX

        self.params = tuple(params)
        if not self.params or len(self.params) > MAX_ACTIONS:
            raise ValueError(f"an action exposes 1 to {MAX_ACTIONS} washout parameters, got "
                             f"{len(self.params)}")
        self.names = tuple(p.name for p in self.params)
        self.size = d = len(self.params)
        ends = np.array([p.ends() for p in self.params], dtype=np.float64)
        log = np.array([p.log for p in self.params], dtype=np.bool_)
        self.n_log = int(log.sum())
        self.reference = np.ascontiguousarray(reference.vector(), dtype=np.float64)
        if self.reference.size > MAX_ACTIONS:
            raise ValueError(f"{self.reference.size} washout parameters; the action record "
                             f"holds {MAX_ACTIONS} (MAX_ACTIONS)")
        self.param_index = np.array([PARAM_INDEX[n] for n in self.names], dtype=np.int64)
        r = np.zeros(1, dtype=ACTION_MAP)
        r["reference"][0, :self.reference.size] = self.reference
        r["param_index"][0, :d] = self.param_index
        r["log"][0, :d] = log
        r["log_col"][0, :d] = np.where(log, np.cumsum(log) - 1, -1)
        r["ref"][0, :d], r["down"][0, :d] = ends[:, 1], ends[:, 1] - ends[:, 0]
        r["up"][0, :d] = ends[:, 2] - ends[:, 1]
        r["size"], r["n_params"] = d, self.reference.size
        self.record = r
        """``(1,)`` the :data:`ACTION_MAP` record."""
        self.space = action_space(self.size)

    def to_params(self, actions: np.ndarray) -> Array:
        """``(B, d)`` actions in [-1, 1] -> ``(B, P)`` full parameter vectors (the reference
        where a parameter is not exposed)."""
        a = np.atleast_2d(np.asarray(actions, dtype=np.float64))
        out = np.broadcast_to(self.reference, (a.shape[0], self.reference.size)).copy()
        for j, p in enumerate(self.params):
            out[:, self.param_index[j]] = p.to_value(a[:, j])
        return out

    def validate(self, actions: object, batch: int, in_force: Array | None = None,
                 all_changed: bool = False, into: Validated | None = None) -> Validated:
        """Check a ``(batch, d)`` batch of actions (see the module docstring); map the members
        whose action differs from ``in_force`` (``(batch, >= d)``; all of them if it is None or
        ``all_changed``). Raises :class:`ActionError` on NaN/inf/shape/dtype. ``into``: arrays
        of a ``batch`` to overwrite (:meth:`buffers`) instead of new ones."""
        a = self._checked(actions, batch)
        if into is None:
            into = self.buffers(batch)
        else:
            into.lin[:] = 0.0
            into.pre[:] = 0.0
        out, clipped, changed, lin, pre = into.action, into.clipped, into.changed, into.lin, \
            into.pre
        prev = out if in_force is None else in_force
        bad = _VALIDATE[a.dtype](a, out, prev, clipped, changed,
                                 all_changed or in_force is None, self.record, lin, pre)
        if bad:
            cols = np.argwhere(~np.isfinite(a))[:, 1]
            names = sorted({self.names[j] for j in cols})
            raise ActionError(f"action contains non-finite values (NaN or inf) for {names}; "
                              f"every entry must be a finite number in [-1, 1]")
        if self.n_log:
            np.exp(pre, out=pre)
        return Validated(out, clipped, changed, lin, pre)

    def buffers(self, batch: int) -> Validated:
        """New arrays of a validated ``batch`` (``lin``, ``pre`` zero), for :meth:`validate`."""
        d = self.size
        return Validated(np.empty((batch, d)), np.empty(batch, dtype=np.int64),
                         np.empty(batch, dtype=np.bool_),
                         np.zeros((batch, d)),   # rows of unchanged members stay 0 (exp(0) is
                         np.zeros((batch, self.n_log)))   # safe)

    def _checked(self, actions: object, batch: int) -> np.ndarray:
        """``actions`` as a C-contiguous, writable float32/float64 ``(batch, d)`` array (the
        kernel's argument type: a read-only array, e.g. ``np.asarray`` of a JAX array or an
        ``np.broadcast_to`` view, is copied), or ActionError."""
        if (type(actions) is np.ndarray and actions.shape == (batch, self.size)
                and actions.dtype in _VALIDATE and actions.flags.c_contiguous
                and actions.flags.writeable):
            return actions                # already what the kernel takes (the common case)
        a = _real_array(actions, batch, self.size, f"{self.size} floats in [-1, 1]",
                        f"shape {(self.size,)} in [-1, 1]",
                        f"one entry per exposed washout parameter: {list(self.names)}",
                        repr_value=True)
        if a.dtype not in _VALIDATE:
            a = a.astype(np.float64)
        if not (a.flags.c_contiguous and a.flags.writeable):
            a = np.array(a, order="C")
        return a


def action_to_params(cfg: EnvConfig, actions: np.ndarray) -> np.ndarray:
    """``(B, d)`` actions in [-1, 1] -> ``(B, P)`` full parameter vectors of the env config
    ``cfg`` (:meth:`ActionMap.to_params` over its exposed parameters and reference)."""
    return ActionMap(cfg.action, cfg.reference).to_params(actions)


def _real_array(actions: object, batch: int, size: int, what: str, expected_text: str,
                entries: str, repr_value: bool = False) -> np.ndarray:
    """``actions`` as a real ``(batch, size)`` array, or an :class:`ActionError` naming what
    is wrong: not an array (``what`` it must be), not real numbers (``expected_text``), or of
    another shape (what its ``entries`` are)."""
    if isinstance(actions, (str, bytes)) or actions is None:
        shown = f" {actions!r}" if repr_value else ""
        raise ActionError(f"action must be an array of {what}, got "
                          f"{type(actions).__name__}{shown}")
    a = np.asarray(actions)
    if a.dtype.kind not in "fiu":
        raise ActionError(f"action must be real numbers (float32 preferred), got dtype "
                          f"{a.dtype}; expected {expected_text}")
    expected = (batch, size)
    if a.shape != expected:
        shown_shape = expected[1:] if batch == 1 else expected
        raise ActionError(f"action has shape {a.shape[1:] if batch == 1 else a.shape}, "
                          f"expected {shown_shape} ({entries})")
    return a


class BankActions:
    """The action of an env with an action bank (:class:`~washout_gym.envs.config.env.ActionBank`):
    one entry per bank vector, ``a`` in [-1, 1]^K, and the parameters in force the blend of the
    vectors with weights ``softmax(temperature * a + prior)`` (in the normalised coordinates of
    the env's :class:`ActionMap`, where the log-scale parameters blend geometrically). Without
    a default vector (prior 0), ``a = 0`` is the bank's mean; one entry at +1 and the rest at
    -1 gives that vector a weight of ``1 / (1 + (K - 1) exp(-2 temperature))`` (0.9997 for
    K = 18 at the default temperature 4), so the agent can choose as well as blend. With
    ``action_bank.default: LABEL`` that vector's prior is ``temperature``: ``a = 0`` is that
    vector (weight 0.994 for K = 19, temperature 8), and another one takes over where its
    entry exceeds the default's by more than 1.

    Args:
        bank: the bank. actions: the env's action map (the vectors' coordinates).
    """

    def __init__(self, bank: ActionBank, actions: ActionMap) -> None:
        self.vectors = np.asarray(bank.vectors, dtype=np.float64)
        if self.vectors.ndim != 2 or self.vectors.shape[1] != actions.size:
            raise ValueError(f"bank vectors of shape {self.vectors.shape}; the action map has "
                             f"{actions.size} entries")
        self.labels = tuple(bank.labels)
        self.temperature = float(bank.temperature)
        self.prior = np.zeros(self.vectors.shape[0])
        """Logit offsets added to ``temperature * a``: ``temperature`` for the default vector
        (so that ``a = 0`` is it, with weight ``1 / (1 + (K - 1) exp(-temperature))``)."""
        if bank.default is not None:
            self.prior[bank.default] = self.temperature
        self.size = self.vectors.shape[0]
        self.names = tuple(f"bank:{label}" for label in self.labels)
        self.space = action_space(self.size)

    def weights(self, a: Array) -> Array:
        """``(B, K)`` the blend weights of ``(B, K)`` actions in [-1, 1]."""
        z = self.temperature * np.asarray(a, dtype=np.float64) + self.prior
        z -= z.max(axis=1, keepdims=True)
        w = np.exp(z)
        w /= w.sum(axis=1, keepdims=True)
        return np.asarray(w)

    def blend(self, actions: object, batch: int) -> tuple[Array, NDArray[np.int64]]:
        """Validate ``(batch, K)`` bank actions (as :meth:`ActionMap.validate`: real, finite,
        clipped to [-1, 1] and counted) and return ``((batch, d)`` the blended actions of the
        env's action map, ``(batch,)`` the clipped count)."""
        a = _real_array(actions, batch, self.size,
                        f"{self.size} floats in [-1, 1] (one weight per bank vector)",
                        f"{self.size} bank weights in [-1, 1]",
                        f"one weight per bank vector: {list(self.labels)}").astype(np.float64)
        if not np.isfinite(a).all():
            raise ActionError("action contains non-finite values (NaN or inf); every bank "
                              "weight must be a finite number in [-1, 1]")
        clipped = ((a < -1.0) | (a > 1.0)).sum(axis=1).astype(np.int64)
        w = self.weights(np.clip(a, -1.0, 1.0))
        return np.ascontiguousarray(np.clip(w @ self.vectors, -1.0, 1.0)), clipped


class MotionActions:
    """The motion-command part of an action (an env config's ``motion_command``,
    :class:`~washout_gym.envs.config.motion_command.MotionCommand`): entry ``j`` in [-1, 1]
    times ``scales[j]`` is the target of axis ``columns[j]`` (x, y, z, phi, theta, psi) in SI
    (residual: pose offset [m, rad]; direct: acceleration [m/s², rad/s²]); out-of-range entries
    are clipped and counted, non-finite ones an :class:`ActionError` naming the entry.

    Args:
        names: the entries' names. columns: each entry's axis. scales: each entry's SI value at
            a = 1.
    """

    def __init__(self, names: Sequence[str], columns: Sequence[int],
                 scales: Sequence[float]) -> None:
        self.names = tuple(names)
        self.columns = np.asarray(columns, dtype=np.intp)
        self.scales = np.asarray(scales, dtype=np.float64)
        if not (len(self.names) == self.columns.size == self.scales.size) \
                or not np.all(self.scales > 0.0):
            raise ValueError("motion actions need one axis and one positive scale per name")
        self.size = len(self.names)

    def targets(self, a: np.ndarray) -> tuple[Array, NDArray[np.int64]]:
        """``(B, size)`` motion entries (real numbers, already shape-checked) -> ``(B, 6)``
        SI targets and ``(B,)`` the clipped count."""
        x = np.asarray(a, dtype=np.float64)
        bad = ~np.isfinite(x)
        if bad.any():
            names = sorted({self.names[j] for j in np.argwhere(bad)[:, 1]})
            raise ActionError(f"action contains non-finite values (NaN or inf) for {names}; "
                              f"every motion-command entry must be a finite number in [-1, 1]")
        clipped = ((x < -1.0) | (x > 1.0)).sum(axis=1).astype(np.int64)
        out = np.zeros((x.shape[0], 6))
        out[:, self.columns] = np.clip(x, -1.0, 1.0) * self.scales
        return out, clipped
