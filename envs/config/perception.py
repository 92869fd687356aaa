"""Vestibular-model data (``configs/perception.yaml``): canal and otolith time constants and
perception thresholds, SI."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from washout_gym.envs.config.reader import Reader, load_yaml
from washout_gym.envs.util.units import DEG


@dataclass(frozen=True)
class PerceptionConfig:
    """Vestibular models (docs/physics.md §6), SI.

    Canals per rotational axis (roll, pitch, yaw): tau_L [s] (3), tau_S [s], tau_a [s];
    otoliths per translational axis: gain K [-], tau_a, tau_L, tau_S [s];
    thresholds: canal [rad/s] (3), otolith [m/s²] (3).
    """

    name: str
    canal_tau_l: tuple[float, float, float]
    canal_tau_s: float
    canal_tau_a: float
    otolith_gain: float
    otolith_tau_a: float
    otolith_tau_l: float
    otolith_tau_s: float
    canal_threshold: tuple[float, float, float]
    otolith_threshold: tuple[float, float, float]
    source: str = ""


def load_perception(path: str | Path = "pkg:perception.yaml") -> PerceptionConfig:
    """Read the vestibular model (:class:`PerceptionConfig`) from the YAML ``path``: the
    canals' and otoliths' time constants [s], the otolith gain and the thresholds (canals
    read in deg/s and stored in rad/s; otoliths in m/s²)."""
    data, src = load_yaml(path)
    r = Reader(data, src)
    name = r.str("name")
    r.str("description", default="")
    c = r.sub("canals")
    tau_l = c.vector("tau_l_s", 3, 0.0, lo_open=True)
    tau_s = c.float("tau_s_s", 0.0, lo_open=True)
    tau_a = c.float("tau_a_s", 0.0, lo_open=True)
    thr_c = c.vector("threshold_deg_s", 3, 0.0, lo_open=True)
    c.raw("source", default="")
    c.finish()
    o = r.sub("otoliths")
    k = o.float("gain", 0.0, lo_open=True)
    o_a = o.float("tau_a_s", 0.0, lo_open=True)
    o_l = o.float("tau_l_s", 0.0, lo_open=True)
    o_s = o.float("tau_s_s", 0.0, lo_open=True)
    thr_o = o.vector("threshold_m_s2", 3, 0.0, lo_open=True)
    o.raw("source", default="")
    o.finish()
    r.finish()
    return PerceptionConfig(
        name, (tau_l[0], tau_l[1], tau_l[2]), tau_s, tau_a, k, o_a, o_l, o_s,
        (thr_c[0] * DEG, thr_c[1] * DEG, thr_c[2] * DEG), (thr_o[0], thr_o[1], thr_o[2]), src)
