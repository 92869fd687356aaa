"""Flights flown by JSBSim and written as JSBSim exports them: its own property names' units
(``ft_sec2`` as ``ft_s2``, radians as JSBSim has them: psi in [0, 2 pi), phi wrapping at +-pi,
the Euler angles jumping through theta = +-90 deg), nothing unwrapped or cleaned.

The manoeuvres are the ones a real export contains and a non-periodic reader gets wrong:
``heading_both_ways`` (from heading 0, a left turn across north, then a right turn back
across it), ``aileron_roll`` (a full 360 deg roll of the F-16), ``loop`` (an inside loop of the
F-16, theta through +-90 deg) and ``orbits`` (a light aircraft turning through several full
headings). Each flight is a fresh ``FGFDMExec`` (deterministic), flown inside a temporary
working directory, recorded every ``every``-th step of JSBSim's 120 Hz.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.scenarios.jsbsim_flight import _in_temp_dir, _new_fdm

COLUMNS = ("t_s,fx_ft_s2,fy_ft_s2,fz_ft_s2,p_rad_s,q_rad_s,r_rad_s,pdot_rad_s2,qdot_rad_s2,"
           "rdot_rad_s2,phi_rad,theta_rad,psi_rad")
PROPS = ("accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2",
         "accelerations/a-pilot-z-ft_sec2", "velocities/p-rad_sec", "velocities/q-rad_sec",
         "velocities/r-rad_sec", "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2",
         "accelerations/rdot-rad_sec2", "attitude/phi-rad", "attitude/theta-rad",
         "attitude/psi-rad")


class _Controls:
    """Offsets from the post-trim controls (JSBSim: elevator > 0 is nose down, aileron > 0
    rolls right)."""

    def __init__(self, fdm: Any, settings: dict[str, float]) -> None:
        self.f = fdm
        self.roll_s = settings.get("roll_s", 1.6)     # full aileron [s]
        self.loop_s = settings.get("loop_s", 14.0)    # elevator pulled [s]
        self.trim = {k: fdm[k] for k in ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm",
                                         "fcs/rudder-cmd-norm")}
        self.theta0 = fdm["attitude/theta-rad"]

    def set(self, key: str, offset: float) -> None:
        self.f[key] = float(np.clip(self.trim[key] + offset, -1.0, 1.0))

    def bank(self, phi_cmd: float, k: float = 1.5, kd: float = 0.3) -> None:
        e = math.remainder(phi_cmd - self.f["attitude/phi-rad"], 2 * math.pi)
        self.set("fcs/aileron-cmd-norm", k * e - kd * self.f["velocities/p-rad_sec"])

    def hold_pitch(self, extra: float = 0.0) -> None:
        e = self.theta0 + extra - self.f["attitude/theta-rad"]
        self.set("fcs/elevator-cmd-norm", -(2.0 * e - 0.5 * self.f["velocities/q-rad_sec"]))


def _heading_both_ways(c: _Controls, t: float) -> None:
    bank = -30.0 if t < 25.0 else 30.0 if t < 60.0 else 0.0
    c.bank(math.radians(bank))
    c.hold_pitch(math.radians(2.0) if bank else 0.0)


def _aileron_roll(c: _Controls, t: float) -> None:
    if 5.0 <= t < 5.0 + c.roll_s:
        c.set("fcs/aileron-cmd-norm", 1.0)
        c.set("fcs/elevator-cmd-norm", -0.05)
    else:
        c.bank(0.0)
        c.hold_pitch()


def _loop(c: _Controls, t: float) -> None:
    if 5.0 <= t < 5.0 + c.loop_s:
        c.set("fcs/elevator-cmd-norm", -0.6)
        c.set("fcs/aileron-cmd-norm", -0.4 * c.f["velocities/p-rad_sec"])
    else:
        c.bank(0.0)
        c.hold_pitch()


def _orbits(c: _Controls, t: float) -> None:
    c.bank(math.radians(45.0) if t > 3.0 else 0.0)
    c.hold_pitch(math.radians(3.0))


MANOEUVRES: dict[str, tuple[str, float, float, float, Callable[[_Controls, float], None]]] = {
    # name -> (model, speed kts, altitude ft, duration s, pilot)
    "heading_both_ways": ("c172p", 100.0, 4000.0, 90.0, _heading_both_ways),
    "aileron_roll": ("f16", 400.0, 10000.0, 60.0, _aileron_roll),
    "loop": ("f16", 450.0, 10000.0, 60.0, _loop),
    "orbits": ("c172p", 100.0, 4000.0, 240.0, _orbits),
}


def fly(manoeuvre: str, every: int = 4, **settings: float) -> np.ndarray:
    """``(N, 13)`` rows (t [s], then :data:`PROPS` in JSBSim's units) of ``manoeuvre``."""
    model, kts, alt, duration, pilot = MANOEUVRES[manoeuvre]
    with _in_temp_dir():
        fdm = _new_fdm(model)
        fdm["ic/h-agl-ft"] = alt
        fdm["ic/vc-kts"] = kts
        fdm["ic/psi-true-deg"] = 0.0
        fdm["ic/gamma-deg"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["gear/gear-cmd-norm"] = 0.0
        for _ in range(2):
            fdm.run()
        fdm["simulation/do_simple_trim"] = 1
        c = _Controls(fdm, settings)
        dt = fdm.get_delta_t()
        n = int(round(duration / dt)) + 1
        rows = []
        for i in range(n):
            if i % every == 0:
                rows.append([i * dt, *(fdm[k] for k in PROPS)])
            pilot(c, i * dt)
            fdm.run()
    return np.array(rows)


def write_csv(path: Path, rows: np.ndarray, name: str, family: str = "jsbsim_exports") -> Path:
    """``rows`` as a recording CSV in JSBSim's units (docs/recordings.md)."""
    head = [f"# name: {name}", f"# family: {family}", COLUMNS]
    path.write_text("\n".join(head + [",".join(f"{v:.10g}" for v in r) for r in rows]) + "\n")
    return path
