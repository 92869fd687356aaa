"""The identity check of the washout (docs/physics.md §4.7): with the motion limits removed and
pass-through parameters, the simulator should reproduce the aircraft's cues almost exactly.

Set-up: the FSAA base with every position, velocity and acceleration limit multiplied by
:data:`UNLIMITED` and the stroke guard off (nothing limits the cab); washout parameters
:func:`pass_through` (gains 1, break frequencies at their lower bound of 1e-3 rad/s, no drift
compensation, no residual tilt); the scenario flown whole through
:func:`~washout_gym.envs.physics.core.simulate`. The result per scenario is the
threshold-normalised perceived-error RMS (0 = identical perceived cues; 1 = just noticeable)
and per channel.

What remains with the exact scheme is the washout's own approximation of "pass-through" (a
second-order high-pass at 1e-3 rad/s still leaks about 2 zeta omega t of a sustained input:
1.4 % after 10 s), the one-sim-step delays of the discrete chain (the washout reads the pose
of the last step; the cab's acceleration is a finite difference of its servo velocity) and the
servo's lag (first order, ``sim.servo_bandwidth``). With the seed's scheme, any sustained
rotation turns the cab's gravity into false specific force.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from washout_gym.envs.config import AxisLimits, SimConfig, WashoutParams, load_washout
from washout_gym.envs.physics.metrics import CHANNELS

UNLIMITED = 1e5
"""Factor on every motion limit of the FSAA base in the identity check."""

DEFAULT_SCENARIOS: tuple[str, ...] = (
    "steps-surge-s1", "sines-sway-s0", "omct-heave-k+0", "omct-pitch-k+3", "omct-roll-k-3",
    "steps-pitch-s1", "steps-roll-s1", "transport_turn-s3", "light_aircraft-turn-s1",
    "fighter-turn-s0", "transport_engine_failure-s0")
"""Scenarios of the default check: translational and rotational synthetic signals (the
rotational ones are channel-isolated, not kinematically consistent: docs/physics.md §7.2) and
JSBSim manoeuvres (consistent by construction)."""


def pass_through(base: WashoutParams | None = None) -> WashoutParams:
    """Washout parameters that pass the aircraft's motion through: every gain 1, every break
    frequency 1e-3 rad/s (the lower bound of the admissible range), no drift compensation, no
    residual tilt (damping ratios and the tilt's own filter as in ``base``)."""
    base = base or load_washout()
    axes = ("x", "y", "z", "roll", "pitch", "yaw")
    return base.replace(**{f"gain_{a}": 1.0 for a in axes},
                        **{f"omega_{a}": 1e-3 for a in axes},
                        **{f"kp_{a}": 0.0 for a in axes}, gain_tilt=0.0)


def unlimited_sim(scheme: str, sim: SimConfig | None = None) -> SimConfig:
    """``sim`` (default: the shipped defaults) on the FSAA base with every limit times
    :data:`UNLIMITED`, the stroke guard off, and the translational ``scheme``."""
    sim = sim or SimConfig()
    lim = sim.fsaa.limits
    big = AxisLimits(*(tuple(v * UNLIMITED for v in a)
                       for a in (lim.position, lim.velocity, lim.acceleration)))
    return dataclasses.replace(sim, base="fsaa", stroke_guard=False, translational_scheme=scheme,
                               fsaa=dataclasses.replace(sim.fsaa, limits=big))


@dataclass(frozen=True)
class IdentityResult:
    """One scenario's identity check: ``scheme``, ``scenario``, the threshold-normalised
    perceived-error RMS over all channels and per channel (:data:`CHANNELS` order), and the
    largest cab excursion [m] (how far the unlimited cab travelled)."""

    scheme: str
    scenario: str
    perceived_error_rms: float
    error_rms: tuple[float, ...]
    max_travel_m: float


def identity_check(scheme: str, names: Sequence[str] = DEFAULT_SCENARIOS,
                   scenario_config: str = "pkg:scenarios.yaml") -> list[IdentityResult]:
    """The identity check (module docstring) of ``scheme`` on the scenarios ``names``."""
    from washout_gym.envs.physics.core import MotionCueingCore, simulate
    from washout_gym.envs.scenarios import ScenarioLibrary

    sim = unlimited_sim(scheme)
    params = pass_through()
    lib = ScenarioLibrary.from_config(scenario_config)
    out = []
    for name in names:
        sc = lib.get(name).resample(sim.dt)
        core = MotionCueingCore(1, sim, params)
        res = simulate(core, np.asarray(sc.specific_force)[None],
                       np.asarray(sc.angular_rate)[None])
        m = res.metrics
        out.append(IdentityResult(scheme, name, float(m.perceived_error_rms[0]),
                                  tuple(float(v) for v in m.error_rms[0]),
                                  float(np.abs(res.pose[0, :, :3]).max())))
    return out


def format_table(results: Sequence[IdentityResult]) -> str:
    """A Markdown table of :func:`identity_check` results."""
    head = ["scheme", "scenario", "perceived error RMS", *(f"{c}" for c in CHANNELS),
            "max travel [m]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        lines.append("| " + " | ".join([r.scheme, r.scenario, f"{r.perceived_error_rms:.4f}",
                                        *(f"{v:.3f}" for v in r.error_rms),
                                        f"{r.max_travel_m:.4g}"]) + " |")
    return "\n".join(lines)
