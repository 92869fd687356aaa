"""Objective Motion Cueing Test (OMCT) style frequency response of a cueing run.

An OMCT scenario (ICAO 9625; :func:`washout_gym.envs.scenarios.synthetic.omct`) drives one
input channel with ``A sin(omega t)``; its ``params`` name the channel and omega. From the
time histories of a run (a replay, :class:`washout_gym.train.evaluation.evaluation.Trace`) three
cab-to-aircraft responses are taken on that channel, each a complex ratio H = gain x
exp(i phase) at omega:

* ``cue``: the cab's motion cue over the aircraft's (specific force [m/s²] for surge, sway,
  heave; body rate [rad/s] for roll, pitch, yaw; at the pilot's head, body axes), the classic
  OMCT response;
* ``perceived``: the perceived cab cue over the perceived aircraft cue (the vestibular models'
  outputs, metrics.CHANNELS);
* ``error``: the perceived error (cab minus aircraft) over the perceived aircraft cue; its gain
  is the error's amplitude relative to the cue (0 = perfect, 1 = as large as the cue itself).

Each amplitude is the least-squares fit of ``a sin(omega t) + b cos(omega t) + c`` over the
second half of the record (after the washout's start-up transient; at the two lowest
frequencies, 0.1 and 0.16 rad/s, whose 60 s records hold less than two periods, that half is
less than one period and the fit leans on the constant term). A phase is in degrees in
(-180, 180], negative = the cab lags.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.scenarios.synthetic import AXES

CHANNEL_INDEX: dict[str, int] = {a: i for i, a in enumerate(AXES)}
"""OMCT input channel -> cue index (fx, fy, fz, p, q, r)."""

RESPONSES: tuple[str, ...] = ("cue", "perceived", "error")
"""The responses of :func:`omct_response`, in report order."""


@dataclass(frozen=True)
class OMCTInput:
    """What an OMCT scenario drives: the channel (surge ... yaw), omega [rad/s], the index k
    (omega = 10^(k/5)) and the amplitude (SI units of the channel)."""

    channel: str
    omega: float
    k: int
    amplitude: float


def omct_input(params: Mapping[str, Any]) -> OMCTInput | None:
    """The OMCT input of a scenario from its ``params`` (None for any other scenario)."""
    if params.get("generator") != "omct":
        return None
    return OMCTInput(str(params["channel"]), float(params["omega_rad_s"]), int(params["k"]),
                     float(params["amplitude_si"]))


def amplitude(t: NDArray[np.float64], x: NDArray[np.float64], omega: float) -> complex:
    """Complex amplitude X of ``x ~ Im(X exp(i omega t)) + c`` by least squares: for
    ``x = A sin(omega t + phi)``, X = A exp(i phi)."""
    m = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(m, x, rcond=None)
    return complex(a, b)


def _ratio(num: complex, den: complex) -> tuple[float, float]:
    """(gain, phase [deg]) of num / den; the phase of a zero response is undefined (nan)."""
    if abs(den) == 0.0:
        return math.nan, math.nan
    h = num / den
    g = float(abs(h))
    return g, (float(np.degrees(np.angle(h))) if g > 1e-12 else math.nan)


def omct_response(trace: Any, inp: OMCTInput) -> dict[str, float]:
    """``{<response>_gain, <response>_phase_deg}`` for :data:`RESPONSES` (module docstring)
    from a trace's time histories (``t``, ``f_ac``, ``w_ac``, ``f_sim``, ``w_sim``,
    ``perceived_ac``, ``perceived_sim``; first axis time)."""
    c = CHANNEL_INDEX[inp.channel]
    half = trace.t.size // 2
    t = trace.t[half:]
    ac = np.concatenate([trace.f_ac, trace.w_ac], axis=1)[half:, c]
    sim = np.concatenate([trace.f_sim, trace.w_sim], axis=1)[half:, c]
    pa = trace.perceived_ac[half:, c]
    ps = trace.perceived_sim[half:, c]
    x_pa = amplitude(t, pa, inp.omega)
    out: dict[str, float] = {}
    for name, (num, den) in (("cue", (amplitude(t, sim, inp.omega),
                                       amplitude(t, ac, inp.omega))),
                             ("perceived", (amplitude(t, ps, inp.omega), x_pa)),
                             ("error", (amplitude(t, ps - pa, inp.omega), x_pa))):
        g, ph = _ratio(num, den)
        out[f"{name}_gain"] = g
        out[f"{name}_phase_deg"] = ph
    return out
