"""Motion-command action modes: what the agent may add to, or put in place of, the washout's
command before the motion base (docs/physics.md §8.8).

The washout (:mod:`.washout`) turns the aircraft's cues into a desired velocity ``v_des``
(x', y', z' [m/s, simulator frame S, z up]; phi', theta', psi' [rad/s, Euler rates]); the motion
base (:mod:`.motion_base`: SPMS emulation or FSAA limits, acceleration limit, servo, stroke guard)
turns that into motion. A motion command acts on ``v_des`` *between* the two, in every sim step,
so whatever it asks for is still limited by the limiter and kept in the stroke by the guard.

Modes (:data:`MODES`; the record's ``mode``):

- ``none`` (0): ``v_des`` is the washout's, untouched.
- ``residual`` (1): the agent sets a residual *pose offset* ``target`` [m, S frame for x, y, z;
  rad for phi, theta] that the cab's washout command is moved by. The offset actually in force,
  ``offset``, follows the target rate-limited: the residual tilt (phi, theta) at no more than
  ``tilt_rate`` [rad/s] (first order: the tilt rate is a step, as the washout's own residual
  tilt), the translations with a velocity limit ``trans_rate`` [m/s] and an acceleration limit
  ``trans_accel`` [m/s²] (second order, so that repositioning the cab gives no step in
  acceleration). It enters the command as the washout's own residual tilt does: its rate joins
  the command, and the drift compensation centres on it,

      v_des,a += offset_rate_a + k_a * offset_a(start of step)

  with ``k_a`` the washout's drift-compensation gain of that axis (``kp_x/y/z`` for the
  translations, ``kp_roll/pitch`` for the angles): drift compensation then pulls the cab to
  the offset instead of to neutral. With a zero target and a zero offset nothing is added at
  all (the base drive bit for bit).
- ``direct`` (2): the agent's ``target`` is the cab's commanded acceleration, x'', y'', z''
  [m/s², S frame] and phi'', theta'', psi'' [rad/s², Euler-angle accelerations], and replaces
  the washout's command: ``v_des,a = v_cmd,a + target_a dt`` with ``v_cmd`` the motion base's
  last limited command (after a guard scale-back, the velocity flown), the reference of the
  acceleration limiter. The washout still runs (its states follow the cab) but its command is
  not used.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config.motion_command import MODES
from washout_gym.envs.physics.jit import Record, kernel, struct
from washout_gym.envs.physics.washout import _K_KPR, _K_KPT

Array = NDArray[np.float64]

NONE, RESIDUAL, DIRECT = 0, 1, 2

MOTION_MODEL = struct([("mode", np.int64), ("tilt_rate", np.float64, (2,)),
                       ("trans_rate", np.float64, (3,)), ("trans_accel", np.float64, (3,)),
                       ("dt", np.float64)])
"""The motion command's constants (record type): mode (:data:`MODES` index); tilt_rate: the
residual tilt's rate limit (phi, theta) [rad/s]; trans_rate, trans_accel: the translational
offset's velocity [m/s] and acceleration [m/s²] limits (x, y, z; S frame); dt [s]."""

MOTION = struct([("target", np.float64, (6,)), ("offset", np.float64, (6,)),
                 ("rate", np.float64, (6,))])
"""One member's motion command (record type). target: what the agent asks for (residual:
pose offset [m, rad; S frame; yaw unused]; direct: acceleration [m/s², rad/s²]). offset,
rate: the residual offset in force and its rate [m/s, rad/s] (residual mode)."""


def motion_model(mode: str, dt: float, tilt_rate: tuple[float, float] = (0.0, 0.0),
                 trans_rate: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 trans_accel: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """A ``(1,)`` :data:`MOTION_MODEL` record (units of the record type)."""
    if mode not in MODES:
        raise ValueError(f"unknown motion-command mode {mode!r}; allowed: {list(MODES)}")
    m = np.zeros(1, dtype=MOTION_MODEL)
    m["mode"], m["dt"] = MODES.index(mode), dt
    m["tilt_rate"], m["trans_rate"], m["trans_accel"] = tilt_rate, trans_rate, trans_accel
    return m


@kernel()
def reset_motion_1(s: Record) -> None:  # pragma: no cover - compiled
    """A member's motion command back to zero (no target, no offset)."""
    s.target[:] = 0.0
    s.offset[:] = 0.0
    s.rate[:] = 0.0


@kernel()
def _follow_2(x: float, v: float, target: float, vmax: float, amax: float,
              dt: float) -> float:  # pragma: no cover - compiled
    """The new rate of an offset ``x`` moving at ``v`` toward ``target`` under a velocity limit
    ``vmax`` and an acceleration limit ``amax`` (a discrete second-order rate limiter: the
    speed from which steps of ``amax dt`` less a step still stop at the target, at most
    ``vmax``, reached by at most ``amax dt`` a step; :func:`motion_command_1` lands the last
    step on the target)."""
    e = target - x
    adt = amax * dt
    want = min(adt * (np.sqrt(0.25 + 2.0 * abs(e) / (adt * dt)) - 0.5), vmax)
    want = want if e >= 0.0 else -want
    dv = min(max(want - v, -amax * dt), amax * dt)
    return v + dv


@kernel()
def motion_command_1(mm: Record, s: Record, wo: Record, command: Array, v_des: Array,
                     col: int) -> None:  # pragma: no cover - compiled
    """Apply a member's motion command (record ``s``, constants ``mm``; module docstring) to
    the washout's desired velocity ``v_des[col:col + 6]`` in place; ``wo`` its washout record
    (drift-compensation gains), ``command`` its motion base's last limited command."""
    if mm.mode == NONE:
        return
    dt = mm.dt
    tg, off, rt = s.target, s.offset, s.rate
    if mm.mode == DIRECT:
        for a in range(6):
            v_des[col + a] = command[a] + tg[a] * dt
        return
    for a in range(5):
        x0 = off[a]
        if tg[a] == 0.0 and x0 == 0.0 and rt[a] == 0.0:
            continue          # nothing to add: the base drive, bit for bit
        e = tg[a] - x0
        if a < 3:
            r = _follow_2(x0, rt[a], tg[a], mm.trans_rate[a], mm.trans_accel[a], dt)
            k = wo.k[_K_KPT + a]
        else:
            lim = mm.tilt_rate[a - 3]
            r = min(max(e / dt, -lim), lim)
            k = wo.k[_K_KPR + a - 3]
        if abs(e) <= abs(r) * dt:     # reaches the target in this step: lands on it, at rest
            off[a] = tg[a]
            rt[a] = 0.0
            r = e / dt
        else:
            off[a] = x0 + r * dt
            rt[a] = r
        v_des[col + a] += r + k * x0

__all__ = ["DIRECT", "MODES", "MOTION", "MOTION_MODEL", "NONE", "RESIDUAL", "motion_command_1",
           "motion_model", "reset_motion_1"]
