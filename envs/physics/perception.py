"""Human vestibular perception models, batched (docs/physics.md §6).

Semicircular canals, per rotational axis (roll, pitch, yaw; Reid & Nahon 1985, Telban &
Cardullo 2005)::

    ω̂ / ω = τ_a τ_L s² / ((1 + τ_a s)(1 + τ_L s)(1 + τ_S s))

with τ_L per axis: a band-pass from angular rate [rad/s, body axes] to perceived rate
[rad/s]; DC gain 0 (a sustained rotation is no longer felt: adaptation τ_a, cupula τ_L).

Otoliths, per translational axis (Young & Meiry 1968, parameters as used by Reid & Nahon)::

    f̂ / f = K (1 + τ_a s) / ((1 + τ_L s)(1 + τ_S s))

from specific force [m/s², body axes, z down] to perceived specific force [m/s²]; DC gain K.

Specific-force input, and why the default is "as given": the otoliths sense the whole specific
force, gravity included; that is what makes residual tilt feel like a sustained push. So by
default the model sees ``f`` as given (f = (0, 0, −g) at rest and level). Because the model
is linear, feeding ``f + (0, 0, g)`` instead (``remove_gravity=True``) changes the perceived
cue by exactly the constant ``K (0, 0, −g)`` once the filters are initialised at rest, and the
simulator-minus-aircraft perceived error, which is what the reward uses, is the same either
way. The gravity-removed form is the one to use where a perceived cue itself is compared with
a threshold or its sign matters (false cues in heave, plots): there the ever-present −K g in z
would otherwise always be "above threshold".

Initial state (*choice*): :meth:`VestibularModel.reset` puts both models in their steady state
for a subject at rest and level (canals at zero; otoliths at the constant rest input), not at
zero, so that a run started at rest has no spurious start-up transient of ``K g`` in z.
Discretisation: Tustin on a controllable-canonical realisation
(:class:`.filters.TransferFunction`), dt as given. A member's two banks are one typed record,
:data:`VESTIBULAR`; one member's step of both models is the compiled :func:`vestibular_step_1`
(:func:`filters.filter2_step`, :func:`filters.filter3_step` per channel), which the core's
compiled sim step calls and :meth:`VestibularModel.step` loops over a batch.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import PerceptionConfig
from washout_gym.envs.physics.filters import (
    IndexLike,
    TransferFunction,
    batch_index,
    filter2_step,
    filter3_step,
)
from washout_gym.envs.physics.jit import A2, B1, F8, Record, c64, kernel, records, struct
from washout_gym.envs.util.units import G0

Array = NDArray[np.float64]

__all__ = ["VestibularModel", "VESTIBULAR", "VESTIBULAR_MODEL", "canal_polynomials",
           "otolith_polynomials", "vestibular_step_1"]

VESTIBULAR = struct([("oto_xu", np.float64, (3, 3)), ("can_xu", np.float64, (4, 3))])
"""One member's vestibular models (record type): the state of the otolith bank (x, y, z;
order 2) and of the canal bank (roll, pitch, yaw; order 3), :class:`~.filters.FilterBank`
layout."""

VESTIBULAR_MODEL = struct([("oto_coef", np.float64, (9, 3)), ("can_coef", np.float64, (16, 3))])
"""The vestibular models' discrete coefficients (record type; the same for every member)."""

_VESTIBULARS, _VESTIBULAR_MODELS = records(VESTIBULAR), records(VESTIBULAR_MODEL)


@kernel()
def vestibular_step_1(v: Record, vm: Record, g: float, remove_gravity: bool, f0: float,
                      f1: float, f2: float, w0: float, w1: float, w2: float, out: Array,
                      col: int) -> None:  # pragma: no cover - compiled
    """One step of both models of one member (its :data:`VESTIBULAR` record ``v``, advanced
    in place; coefficients ``vm``, :data:`VESTIBULAR_MODEL`): ``f`` [m/s², body axes, gravity
    included] and ``w`` [rad/s] in, plus (0, 0, ``g``) on ``f`` when ``remove_gravity``;
    perceived (f_hat [m/s²], omega_hat [rad/s]) to ``out[col:col + 6]``."""
    if remove_gravity:
        f0 = f0 + 0.0
        f1 = f1 + 0.0
        f2 = f2 + g
    oc, ox, cc, cx = vm.oto_coef, v.oto_xu, vm.can_coef, v.can_xu
    out[col] = filter2_step(oc, ox, 0, f0)
    out[col + 1] = filter2_step(oc, ox, 1, f1)
    out[col + 2] = filter2_step(oc, ox, 2, f2)
    out[col + 3] = filter3_step(cc, cx, 0, w0)
    out[col + 4] = filter3_step(cc, cx, 1, w1)
    out[col + 5] = filter3_step(cc, cx, 2, w2)


@kernel((_VESTIBULARS, _VESTIBULAR_MODELS, F8, B1, A2, A2, A2))
def _step_batch(v: np.ndarray, vm: np.ndarray, g: float, remove_gravity: bool, f: Array,
                w: Array, out: Array) -> None:  # pragma: no cover - compiled
    for b in range(f.shape[0]):
        vestibular_step_1(v[b], vm[0], g, remove_gravity, f[b, 0], f[b, 1], f[b, 2], w[b, 0],
                          w[b, 1], w[b, 2], out[b], 0)


def canal_polynomials(cfg: PerceptionConfig) -> tuple[Array, Array]:
    """Numerators ``(3, 3)`` and denominators ``(3, 4)`` in s (highest power first) of the
    canal model for roll, pitch, yaw [s-polynomials, time constants in s]."""
    ta, ts = cfg.canal_tau_a, cfg.canal_tau_s
    num = np.array([[ta * tl, 0.0, 0.0] for tl in cfg.canal_tau_l])
    den = np.array([np.polymul(np.polymul([ta, 1.0], [tl, 1.0]), [ts, 1.0])
                    for tl in cfg.canal_tau_l])
    return num, den


def otolith_polynomials(cfg: PerceptionConfig) -> tuple[Array, Array]:
    """Numerator ``(2,)`` and denominator ``(3,)`` in s of the otolith model (all axes)."""
    num = cfg.otolith_gain * np.array([cfg.otolith_tau_a, 1.0])
    den = np.asarray(np.polymul([cfg.otolith_tau_l, 1.0], [cfg.otolith_tau_s, 1.0]),
                     dtype=np.float64)
    return num, den


class VestibularModel:
    """Canal and otolith models for ``batch`` members at sim step ``dt`` [s] (module doc).

    Args:
        cfg: the perception config (:func:`config.load_perception`), SI.
        batch: number of members B.
        dt: sim step [s].
        remove_gravity: feed the otoliths ``f + (0, 0, g)`` instead of ``f`` (module doc).
        g: gravity [m/s²].
        state: an array of ``batch`` :data:`VESTIBULAR` records to work in (a field of a larger
            record, e.g. the core's); default: its own.

    Attributes:
        thresholds: ``(6,)`` perception thresholds: otoliths x, y, z [m/s²], then canals
            roll, pitch, yaw [rad/s] (from ``cfg``), in the order of ``(f_hat, omega_hat)``.
        state: the ``(B,)`` :data:`VESTIBULAR` records the compiled step takes.
        canal, otolith: the discrete models as
            :class:`~washout_gym.envs.physics.filters.TransferFunction` s (3 channels each):
            their coefficients fill :attr:`model`, and their ``frequency_response`` is that of
            what the compiled step runs.
    """

    def __init__(self, cfg: PerceptionConfig, batch: int, dt: float, *,
                 remove_gravity: bool = False, g: float = G0,
                 state: np.ndarray | None = None) -> None:
        self.cfg = cfg
        self.batch, self.dt, self.g = int(batch), float(dt), float(g)
        self.remove_gravity = bool(remove_gravity)
        cn, cd = canal_polynomials(cfg)
        on, od = otolith_polynomials(cfg)
        self.canal = TransferFunction(self.batch, 3, self.dt, cn, cd)
        self.otolith = TransferFunction(self.batch, 3, self.dt, on, od)
        self.g_vec = np.array([0.0, 0.0, self.g])
        self.state = np.zeros(self.batch, dtype=VESTIBULAR) if state is None else state
        if self.state.shape != (self.batch,) or self.state.dtype != VESTIBULAR:
            raise ValueError(f"state must be ({self.batch},) records of VESTIBULAR")
        if self.otolith.order != 2 or self.canal.order != 3:
            raise ValueError("the otolith model must be of order 2 and the canal model of "
                             "order 3 (seed models)")
        self.model = np.zeros(1, dtype=VESTIBULAR_MODEL)
        """``(1,)`` the :data:`VESTIBULAR_MODEL` record (the coefficients of every member)."""
        self.model["oto_coef"] = self.otolith.bank.coef[0]
        self.model["can_coef"] = self.canal.bank.coef[0]
        # the rest state (every member has the same models): computed once, copied on reset
        f_rest = np.zeros(3) if self.remove_gravity else -self.g_vec
        self.otolith.reset([0], u0=f_rest)
        self.canal.reset([0], u0=np.zeros(3))
        self.rest = (self.otolith.bank.xu[0].copy(), self.canal.bank.xu[0].copy())
        """The state of both models at rest and level: ``(otolith xu (3, 3), canal xu
        (4, 3))`` (the same for every member)."""
        self.thresholds: Array = np.array([*cfg.otolith_threshold, *cfg.canal_threshold],
                                          dtype=np.float64)
        self.thresholds.setflags(write=False)
        self.reset()

    def reset(self, idx: IndexLike = None, f0: ArrayLike | None = None,
              omega0: ArrayLike | None = None) -> None:
        """Put members ``idx`` (None = all) in the steady state for a constant input.

        ``f0``: ``(3,)`` or ``(len(idx), 3)`` specific force [m/s², body axes, gravity
        included as for :meth:`step`]; default: at rest and level, (0, 0, −g).
        ``omega0``: constant body rate [rad/s]; default 0 (the canals' steady state is
        "nothing felt" for any constant rate).
        """
        sel = batch_index(idx, self.batch)
        if f0 is None and omega0 is None:
            self.state["oto_xu"][sel], self.state["can_xu"][sel] = self.rest
            return
        f = -self.g_vec if f0 is None else np.asarray(f0, dtype=np.float64)
        if self.remove_gravity:
            f = f + self.g_vec
        self.otolith.reset(sel, u0=f)
        self.canal.reset(sel, u0=np.zeros(3) if omega0 is None else omega0)
        self.state["oto_xu"][sel] = self.otolith.bank.xu[sel]
        self.state["can_xu"][sel] = self.canal.bank.xu[sel]

    def step(self, f: ArrayLike, omega: ArrayLike) -> tuple[Array, Array]:
        """One step: ``f`` ``(B, 3)`` [m/s², body axes, z down, gravity included] and
        ``omega`` ``(B, 3)`` [rad/s, body axes] -> ``(f_hat (B, 3) [m/s²], omega_hat (B, 3)
        [rad/s])``."""
        fi = c64(f)
        w = c64(omega)
        shape = (self.batch, 3)
        if fi.shape != shape or w.shape != shape:
            raise ValueError(f"f and omega must have shape {shape}, got {fi.shape}, {w.shape}")
        out = np.empty((self.batch, 6))
        _step_batch(self.state, self.model, self.g, self.remove_gravity, fi, w, out)
        return out[:, :3], out[:, 3:]
