"""The fused sim step: the whole chain of :mod:`washout_gym.envs.physics.core` in one compiled call.

At batch 1 a sim step is a few hundred floating-point operations, and the cost of calling into
compiled code (or numpy) once per concept would dominate it. :func:`core_step` therefore
chains, in one numba call, the per-concept kernels that the modules' own methods call:

    washout.washout_step -> motion_base.spms_base_step -> (stroke check passed?)
      -> motion_base.spms_check -> motion_base.cab_cues_step -> perception.vestibular_step

It holds no physics of its own. The stroke guard's scale-back is the one part that stays in
numpy (it runs rarely): if the guard is enabled and some member's step would take a leg out of
its stroke, the kernel stops after the base's candidate step (``done`` False) and leaves the
stroke check, the cab cues and the simulator-side perception to the caller
(:meth:`.core.MotionCueingCore.step`), which finishes
them through the modules' methods (the same kernels).

Determinism: members are independent and every loop over the batch runs them in order with the
same code, so a member's result does not depend on the batch size; no fastmath, no parallel
reductions.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import A1, A2, A3, B1, F8
from washout_gym.envs.physics.motion_base import _TOL, cab_cues_step, spms_base_step, spms_check
from washout_gym.envs.physics.perception import vestibular_step
from washout_gym.envs.physics.washout import washout_step

Array = NDArray[np.float64]

__all__ = ["core_step"]


@numba.njit(cache=True)
def _join(a: Array, b: Array) -> Array:  # pragma: no cover - compiled
    """``(B, 3)`` and ``(B, 3)`` side by side: ``(B, 6)``."""
    out = np.empty((a.shape[0], 6))
    for i in range(a.shape[0]):
        for k in range(3):
            out[i, k] = a[i, k]
            out[i, 3 + k] = b[i, k]
    return out


@numba.njit((A3, A3, A2, A2, F8, F8,                      # washout
             A2, A2, F8, F8, F8, F8, F8, B1, A1, A1, A1, F8, F8, B1,   # base constants
             A2, A2, A1,                                  # cab cues
             A3, A3, A3, A3, A3, A3, A3, A3, A1, B1,      # perception
             A2, A2, A2, A3, A2, A2), cache=True)         # base state, aircraft cues
def core_step(wo_coef: Array, wo_xu: Array, wo_st: Array, wo_k: Array, g: float, dt: float,
              upper: Array, lower: Array, neutral_height: float, leg_min: float,
              leg_max: float, lmin2: float, lmax2: float, seed: bool, p_l: Array, v_l: Array,
              a_l: Array, servo_alpha: float, base_dt: float, guard_enabled: bool,
              prev_velocity: Array, prev_rate: Array, head: Array,
              pa_oc: Array, pa_ox: Array, pa_cc: Array, pa_cx: Array,
              ps_oc: Array, ps_ox: Array, ps_cc: Array, ps_cx: Array,
              g_vec: Array, remove_gravity: bool, pose: Array, velocity: Array,
              command: Array, l_now: Array, f_ac: Array, omega_ac: Array
              ):  # noqa: ANN202 - a long tuple, unpacked by the one caller  # pragma: no cover
    """One sim step of the chain (module docstring); state arrays are advanced in place.

    Arguments, in groups: the washout's (:func:`washout.washout_step`), the SPMS base's
    constants (:func:`motion_base.spms_base_step`; ``guard_enabled``), the cab cues' state
    (:func:`motion_base.cab_cues_step`), the aircraft- and simulator-side perception banks
    (:func:`perception.vestibular_step`) -- all of them arrays that keep their identity, updated
    in place -- then the base's state (pose, servo velocity, last command, leg vectors; new
    arrays every step) and the aircraft cues ``f_ac`` [m/s², body axes, gravity included] and
    ``omega_ac`` [rad/s], ``(B, 3)``.

    Returns ``(command, perceived_ac, base, done, sim)``: the washout's desired velocity
    ``(B, 6)``; the perceived aircraft cues ``(B, 6)``; the tuple of
    :func:`motion_base.spms_base_step`; ``done``; and, when done, ``(margins, violation,
    f_sim, omega_sim, perceived_sim)`` (unfilled otherwise).
    """
    cmd, _, _ = washout_step(wo_coef, wo_xu, wo_st, wo_k, g, dt, f_ac, omega_ac, pose)
    fa, wa = vestibular_step(pa_oc, pa_ox, pa_cc, pa_cx, f_ac, omega_ac, g_vec, remove_gravity)
    base = spms_base_step(pose, velocity, command, cmd, l_now, upper, lower, neutral_height,
                          leg_min, leg_max, lmin2, lmax2, seed, p_l, v_l, a_l, servo_alpha,
                          base_dt)
    nb = pose.shape[0]
    done = not guard_enabled or base[9].all()
    if not done:
        return (cmd, _join(fa, wa), base, False,
                (np.empty((nb, 6)), np.empty(nb, dtype=np.bool_), np.empty((nb, 3)),
                 np.empty((nb, 3)), np.empty((nb, 6))))
    vel, cand, T, legs = base[3], base[5], base[6], base[8]
    margins, violation = spms_check(cand, legs, leg_min, leg_max, p_l, _TOL)
    f_sim, w_sim = cab_cues_step(cand, vel, T, prev_velocity, prev_rate, head, g, dt)
    fs, ws = vestibular_step(ps_oc, ps_ox, ps_cc, ps_cx, f_sim, w_sim, g_vec, remove_gravity)
    return cmd, _join(fa, wa), base, True, (margins, violation, f_sim, w_sim, _join(fs, ws))
