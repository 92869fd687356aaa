"""Synthetic, seeded test signals at the pilot station (docs/physics.md §7, first source).

Every generator takes a ``numpy.random.Generator`` (randomness comes only from it), a variant
(an axis, a group of axes, or an OMCT channel and frequency) and its family's parameters from
``configs/scenarios.yaml``, and returns a :class:`Scenario` with ``source = "synthetic"``.

Synthetic scenarios are channel-isolated test signals, the convention of the Objective Motion
Cueing Test: the specific force is (0, 0, -g) [m/s², body axes, z down] plus the signal's
translational part, and the body rates [rad/s] are the signal's rotational part. They are NOT
made kinematically consistent (a roll-rate pulse does not tilt gravity into the sway channel);
attitude is therefore left out (None) and the angular acceleration [rad/s²] is the time
derivative of the rate (central differences).

Axes: ``surge``/``sway``/``heave`` drive f_x/f_y/f_z; ``roll``/``pitch``/``yaw`` drive p/q/r.
A positive heave signal is a positive z (downward) specific-force increment.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from washout_gym.envs.config import Reader
from washout_gym.envs.scenarios.record import Array, Scenario
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.units import DEG, G0

AXES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
TRANSLATIONAL = AXES[:3]
ROTATIONAL = AXES[3:]

OMCT_K: tuple[int, ...] = tuple(range(-5, 7))
"""OMCT frequency indices: omega_k = 10^(k/5) rad/s, k = -5..6, i.e. 0.1 ... 15.85 rad/s
(ICAO 9625 Vol. I, 4th ed., Objective Motion Cueing Test)."""

OMCT_TESTS: dict[str, tuple[str, ...]] = {
    "pitch": ("pitch->pitch", "pitch->surge"),
    "roll": ("roll->roll", "roll->sway"),
    "yaw": ("yaw->yaw",),
    "surge": ("surge->surge", "surge->pitch"),
    "sway": ("sway->sway", "sway->roll"),
    "heave": ("heave->heave",),
}
"""The ten OMCT tests (ICAO 9625) by input channel. The four cross-coupling tests share the
input of a direct test; surge->pitch and sway->roll are those in which the tilt-coordination
channel is exercised, pitch->surge and roll->sway those in which rotation leaks into the
specific force. One scenario per input channel and frequency serves all tests of that input."""


def omct_omega(k: int) -> float:
    """OMCT test frequency [rad/s] for index ``k`` (ICAO 9625): 10^(k/5)."""
    return float(10.0 ** (k / 5.0))


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Amplitudes:
    """Amplitude ranges: translational [g] (converted to m/s² with g = 9.80665) and
    rotational [deg/s]. Each is (low, high); a draw is uniform, with a random sign."""

    accel_g: tuple[float, float]
    rate_deg_s: tuple[float, float]


def _read_range(r: Reader, key: str, lo: float, hi: float) -> tuple[float, float]:
    v = r.vector(key, 2, lo, hi)
    if v[0] > v[1]:
        raise r.error(key, list(v), "[low, high] with low <= high")
    return (v[0], v[1])


def _read_amplitudes(r: Reader) -> Amplitudes:
    return Amplitudes(_read_range(r, "amplitude_g", 0.0, 2.0),
                      _read_range(r, "amplitude_deg_s", 0.0, 60.0))


@dataclass(frozen=True)
class StepParams:
    """Steps (``width_s`` = None) and pulses: onset [s] drawn in ``onset_s``, width [s] drawn
    in ``width_s``; edges are raised-cosine ramps of ``rise_s`` [s]."""

    duration_s: float
    onset_s: tuple[float, float]
    rise_s: float
    amplitudes: Amplitudes
    width_s: tuple[float, float] | None = None


@dataclass(frozen=True)
class SineParams:
    """One sinusoid per scenario: frequency [rad/s] log-uniform in ``omega_rad_s``, amplitude
    drawn from ``amplitudes``, random phase; raised-cosine fade in/out over ``fade_s`` [s]."""

    duration_s: float
    omega_rad_s: tuple[float, float]
    fade_s: float
    amplitudes: Amplitudes


@dataclass(frozen=True)
class MultisineParams:
    """Sum of ``components`` sines per axis of the variant's group, frequencies [rad/s]
    log-uniform in ``omega_rad_s``, random phases, amplitudes equal and scaled so each axis has
    the RMS ``rms_g`` [g] (translational) or ``rms_deg_s`` [deg/s] (rotational) before fades."""

    duration_s: float
    components: int
    omega_rad_s: tuple[float, float]
    fade_s: float
    rms_g: float
    rms_deg_s: float
    groups: Mapping[str, tuple[str, ...]]


@dataclass(frozen=True)
class OMCTParams:
    """OMCT-style sinusoid (ICAO 9625): ``cycles`` periods, duration clipped to
    [``min_duration_s``, ``max_duration_s``]; translational amplitude ``amplitude_m_s2``;
    rotational rate amplitude min(``rate_amplitude_deg_s``, ``attitude_amplitude_deg`` * omega)
    so that low frequencies do not demand large attitudes. The amplitudes are this project's
    choice (small-signal, inside pilot-station realism), not the document's."""

    cycles: float
    min_duration_s: float
    max_duration_s: float
    amplitude_m_s2: float
    rate_amplitude_deg_s: float
    attitude_amplitude_deg: float


def read_params(generator: str, r: Reader, variants: list[str]) -> Any:
    """Read a synthetic family's ``params`` mapping for ``generator`` (strict)."""
    p: Any
    if generator in ("steps", "pulses"):
        p = StepParams(
            duration_s=r.float("duration_s", 20.0, 60.0),
            onset_s=_read_range(r, "onset_s", 0.0, 30.0),
            rise_s=r.float("rise_s", 0.01, 5.0),
            amplitudes=_read_amplitudes(r),
            width_s=_read_range(r, "width_s", 0.05, 30.0) if generator == "pulses" else None)
        _check_axes(r, variants, AXES)
    elif generator == "sines":
        p = SineParams(
            duration_s=r.float("duration_s", 20.0, 60.0),
            omega_rad_s=_read_range(r, "omega_rad_s", 0.01, 50.0),
            fade_s=r.float("fade_s", 0.0, 10.0),
            amplitudes=_read_amplitudes(r))
        _check_axes(r, variants, AXES)
    elif generator == "multisine":
        g = r.sub("groups")
        groups: dict[str, tuple[str, ...]] = {}
        for v in variants:
            axes = g.raw(v)
            if not isinstance(axes, list) or not axes or any(a not in AXES for a in axes):
                raise g.error(v, axes, f"a non-empty list of axes from {list(AXES)}")
            groups[v] = tuple(axes)
        g.finish()
        p = MultisineParams(
            duration_s=r.float("duration_s", 20.0, 60.0),
            components=r.int("components", 1, 20),
            omega_rad_s=_read_range(r, "omega_rad_s", 0.01, 50.0),
            fade_s=r.float("fade_s", 0.0, 10.0),
            rms_g=r.float("rms_g", 0.0, 1.0),
            rms_deg_s=r.float("rms_deg_s", 0.0, 30.0),
            groups=groups)
    elif generator == "omct":
        p = OMCTParams(
            cycles=r.float("cycles", 0.5, 100.0),
            min_duration_s=r.float("min_duration_s", 1.0, 600.0),
            max_duration_s=r.float("max_duration_s", 1.0, 600.0),
            amplitude_m_s2=r.float("amplitude_m_s2", 0.0, 20.0, lo_open=True),
            rate_amplitude_deg_s=r.float("rate_amplitude_deg_s", 0.0, 60.0, lo_open=True),
            attitude_amplitude_deg=r.float("attitude_amplitude_deg", 0.0, 45.0, lo_open=True))
        if p.min_duration_s > p.max_duration_s:
            raise r.error("min_duration_s", p.min_duration_s, "<= max_duration_s")
        _check_axes(r, [omct_variant_channel(v) for v in variants], AXES)
    else:
        raise ConfigError(f"{r.source}: unknown synthetic generator {generator!r}; allowed: "
                          f"{list(GENERATORS)}")
    r.finish()
    return p


def _check_axes(r: Reader, variants: list[str], allowed: tuple[str, ...]) -> None:
    for v in variants:
        if v not in allowed:
            raise ConfigError(f"{r.source}: key '{r.prefix}variants': {v!r} is not allowed; "
                              f"expected axes from {list(allowed)}")


def omct_variants(channels: list[str], ks: list[int]) -> list[str]:
    """Variant labels ``'<channel>-k<k:+d>'`` of the OMCT family, in channel, k order."""
    return [f"{c}-k{k:+d}" for c in channels for k in ks]


def omct_variant_channel(variant: str) -> str:
    """The channel of an OMCT variant label (``'surge-k+1'`` -> ``'surge'``; see
    :func:`omct_variants`)."""
    return variant.rsplit("-k", 1)[0]


# ---------------------------------------------------------------------------------------------
# Signal helpers
# ---------------------------------------------------------------------------------------------


def _grid(duration_s: float, dt: float) -> Array:
    n = int(round(duration_s / dt)) + 1
    return np.arange(n, dtype=np.float64) * dt


def _smooth_edge(t: Array, t0: float, rise: float) -> Array:
    """0 before t0, 1 after t0 + rise, a raised-cosine ramp in between."""
    x = np.clip((t - t0) / rise, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def _fade(t: Array, fade: float) -> Array:
    if fade <= 0.0:
        return np.ones_like(t)
    return _smooth_edge(t, 0.0, fade) * _smooth_edge(t[-1] - t, 0.0, fade)


def _draw_amplitude(rng: np.random.Generator, axis: str, amps: Amplitudes) -> float:
    """Signed amplitude in SI: [m/s²] for translational axes, [rad/s] for rotational."""
    lo, hi = amps.accel_g if axis in TRANSLATIONAL else amps.rate_deg_s
    mag = float(rng.uniform(lo, hi))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    return sign * mag * (G0 if axis in TRANSLATIONAL else DEG)


def _assemble(name: str, family: str, t: Array, signals: Mapping[str, Array],
              params: dict[str, Any]) -> Scenario:
    """Channel-isolated scenario: f = (0, 0, -g) + translational signals [m/s²], rates =
    rotational signals [rad/s], angular accel = d(rate)/dt [rad/s²]."""
    n = t.shape[0]
    f = np.zeros((n, 3))
    f[:, 2] = -G0
    w = np.zeros((n, 3))
    for axis, sig in signals.items():
        i = AXES.index(axis)
        if i < 3:
            f[:, i] += sig
        else:
            w[:, i - 3] += sig
    wdot = np.asarray(np.gradient(w, t, axis=0), dtype=np.float64)
    return Scenario(name, family, "synthetic", t, f, w, wdot, None, params)


# ---------------------------------------------------------------------------------------------
# Generators
# ---------------------------------------------------------------------------------------------


def steps(name: str, family: str, variant: str, rng: np.random.Generator, p: StepParams,
          dt: float) -> Scenario:
    """A step (or, with ``width_s``, a pulse) on one axis: amplitude A [m/s² or rad/s] from
    ``onset`` [s], raised-cosine edges of ``rise_s``; a pulse returns to 0 after ``width``."""
    t = _grid(p.duration_s, dt)
    amp = _draw_amplitude(rng, variant, p.amplitudes)
    onset = float(rng.uniform(*p.onset_s))
    sig = _smooth_edge(t, onset, p.rise_s)
    params: dict[str, Any] = {"axis": variant, "amplitude_si": amp, "onset_s": onset,
                              "rise_s": p.rise_s}
    if p.width_s is not None:
        width = float(rng.uniform(*p.width_s))
        sig = sig - _smooth_edge(t, onset + width, p.rise_s)
        params["width_s"] = width
    return _assemble(name, family, t, {variant: amp * sig}, params)


def sines(name: str, family: str, variant: str, rng: np.random.Generator, p: SineParams,
          dt: float) -> Scenario:
    """A x fade(t) x sin(omega t + phase) on one axis [m/s² or rad/s]."""
    t = _grid(p.duration_s, dt)
    amp = _draw_amplitude(rng, variant, p.amplitudes)
    omega = float(np.exp(rng.uniform(np.log(p.omega_rad_s[0]), np.log(p.omega_rad_s[1]))))
    phase = float(rng.uniform(0.0, 2.0 * np.pi))
    sig = amp * _fade(t, p.fade_s) * np.sin(omega * t + phase)
    return _assemble(name, family, t, {variant: sig},
                     {"axis": variant, "amplitude_si": amp, "omega_rad_s": omega,
                      "phase_rad": phase, "fade_s": p.fade_s})


def multisine(name: str, family: str, variant: str, rng: np.random.Generator,
              p: MultisineParams, dt: float) -> Scenario:
    """Sum of sines on each axis of the variant's group; equal component amplitudes
    a = rms * sqrt(2 / components) give the axis RMS ``rms`` (uncorrelated components)."""
    t = _grid(p.duration_s, dt)
    env = _fade(t, p.fade_s)
    signals: dict[str, Array] = {}
    comps: dict[str, Any] = {}
    for axis in p.groups[variant]:
        rms = p.rms_g * G0 if axis in TRANSLATIONAL else p.rms_deg_s * DEG
        a = rms * math.sqrt(2.0 / p.components)
        om = np.exp(rng.uniform(np.log(p.omega_rad_s[0]), np.log(p.omega_rad_s[1]),
                                size=p.components))
        ph = rng.uniform(0.0, 2.0 * np.pi, size=p.components)
        signals[axis] = env * np.sum(a * np.sin(np.outer(t, om) + ph), axis=1)
        comps[axis] = {"rms_si": rms, "amplitude_si": a, "omega_rad_s": om.tolist(),
                       "phase_rad": ph.tolist()}
    return _assemble(name, family, t, signals, {"group": variant, "components": comps,
                                                "fade_s": p.fade_s})


def omct(name: str, family: str, variant: str, rng: np.random.Generator, p: OMCTParams,
         dt: float) -> Scenario:
    """OMCT-style sinusoid A sin(omega_k t) on one input channel (ICAO 9625), omega_k =
    10^(k/5) rad/s. Deterministic (``rng`` unused). ``params['omct_tests']`` lists the OMCT
    tests (direct and cross-coupling) that use this input."""
    del rng
    channel = omct_variant_channel(variant)
    k = int(variant.rsplit("-k", 1)[1])
    omega = omct_omega(k)
    duration = min(max(p.cycles * 2.0 * np.pi / omega, p.min_duration_s), p.max_duration_s)
    t = _grid(duration, dt)
    if channel in TRANSLATIONAL:
        amp = p.amplitude_m_s2
    else:
        amp = min(p.rate_amplitude_deg_s, p.attitude_amplitude_deg * omega) * DEG
    sig = amp * np.sin(omega * t)
    return _assemble(name, family, t, {channel: sig},
                     {"channel": channel, "k": k, "omega_rad_s": omega, "amplitude_si": amp,
                      "omct_tests": list(OMCT_TESTS[channel])})


def _pulses(name: str, family: str, variant: str, rng: np.random.Generator, p: StepParams,
            dt: float) -> Scenario:
    return steps(name, family, variant, rng, p, dt)


GENERATORS: dict[str, Callable[..., Scenario]] = {
    "steps": steps, "pulses": _pulses, "sines": sines, "multisine": multisine, "omct": omct,
}
"""Synthetic generator name -> function (name, family, variant, rng, params, dt)."""
