"""Washout parameters: the parameter vector's names, order and admissible ranges, and named
parameter sets (``configs/washout/*.yaml``), SI."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from washout_gym.envs.config.motion import AXES
from washout_gym.envs.config.reader import Reader, load_yaml
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.units import DEG

PARAM_NAMES: tuple[str, ...] = (
    "gain_x", "gain_y", "gain_z",
    "omega_x", "omega_y", "omega_z",
    "zeta_x", "zeta_y", "zeta_z",
    "kp_x", "kp_y", "kp_z",
    "gain_roll", "gain_pitch", "gain_yaw",
    "omega_roll", "omega_pitch", "omega_yaw",
    "kp_roll", "kp_pitch", "kp_yaw",
    "gain_tilt", "omega_tilt", "zeta_tilt", "tilt_rate_max",
)
"""Order of the washout parameter vector used by the batched core.

gain_* [-]; omega_* break frequencies [rad/s]; zeta_* damping ratios [-]; kp_* drift
(position-feedback) gains [1/s]; tilt_rate_max [rad/s]."""

PARAM_INDEX: dict[str, int] = {n: i for i, n in enumerate(PARAM_NAMES)}

PARAM_BOUNDS: dict[str, tuple[float, float]] = {
    **{f"gain_{a}": (0.0, 2.0) for a in AXES},
    **{f"omega_{a}": (1e-3, 50.0) for a in AXES},
    **{f"zeta_{a}": (0.05, 5.0) for a in ("x", "y", "z")},
    **{f"kp_{a}": (0.0, 10.0) for a in AXES},
    "gain_tilt": (0.0, 2.0),
    "omega_tilt": (1e-3, 50.0),
    "zeta_tilt": (0.05, 5.0),
    "tilt_rate_max": (0.0, 30.0 * DEG),
}
"""Physically admissible range of each parameter (validation, not the action range)."""


@dataclass(frozen=True)
class WashoutParams:
    """One named set of washout parameters (docs/physics.md §4), SI."""

    name: str
    values: tuple[float, ...]
    source: str = ""

    def __post_init__(self) -> None:
        if len(self.values) != len(PARAM_NAMES):
            raise ConfigError(f"WashoutParams needs {len(PARAM_NAMES)} values, "
                              f"got {len(self.values)}")

    def __getitem__(self, name: str) -> float:
        return self.values[PARAM_INDEX[name]]

    def vector(self) -> np.ndarray:
        """The parameters as a ``(P,)`` float64 vector in :data:`PARAM_NAMES` order."""
        return np.array(self.values, dtype=np.float64)

    def replace(self, **changes: float) -> WashoutParams:
        """A copy with the parameters named in ``changes`` set (SI); a :class:`ConfigError` for an
        unknown name."""
        vals = list(self.values)
        for k, v in changes.items():
            if k not in PARAM_INDEX:
                raise ConfigError(f"unknown washout parameter {k!r}; allowed: "
                                  f"{list(PARAM_NAMES)}")
            vals[PARAM_INDEX[k]] = float(v)
        return WashoutParams(self.name, tuple(vals), self.source)


def load_washout(path: str | Path = "pkg:washout/reference_spms.yaml") -> WashoutParams:
    """Read a washout parameter set from the YAML ``path`` (translational x/y/z, rotational
    roll/pitch/yaw and tilt sections), each value checked against :data:`PARAM_BOUNDS`; the
    tilt rate limit is read in deg/s and stored in rad/s."""
    data, src = load_yaml(path)
    r = Reader(data, src)
    name = r.str("name")
    r.str("description", default="")
    vals: dict[str, float] = {}

    def rd(rr: Reader, key: str, pname: str, scale: float = 1.0) -> None:
        lo, hi = PARAM_BOUNDS[pname]
        vals[pname] = rr.float(key, lo / scale, hi / scale) * scale

    t = r.sub("translational")
    for ax in ("x", "y", "z"):
        a = t.sub(ax)
        rd(a, "gain", f"gain_{ax}")
        rd(a, "omega", f"omega_{ax}")
        rd(a, "zeta", f"zeta_{ax}")
        rd(a, "kp", f"kp_{ax}")
        a.finish()
    t.finish()
    rot = r.sub("rotational")
    for ax in ("roll", "pitch", "yaw"):
        a = rot.sub(ax)
        rd(a, "gain", f"gain_{ax}")
        rd(a, "omega", f"omega_{ax}")
        rd(a, "kp", f"kp_{ax}")
        a.finish()
    rot.finish()
    tl = r.sub("tilt")
    rd(tl, "gain", "gain_tilt")
    rd(tl, "omega", "omega_tilt")
    rd(tl, "zeta", "zeta_tilt")
    rd(tl, "rate_limit_deg_s", "tilt_rate_max", DEG)
    tl.finish()
    r.finish()
    return WashoutParams(name, tuple(vals[n] for n in PARAM_NAMES), src)


STATIC_AGENT_KIND = "static"
"""The ``kind`` of a static agent file (``washout-gym tune``'s ``best.json``, docs/results'
``tuned.json``), which :func:`load_reference` accepts as a parameter set."""


def load_reference(path: str | Path) -> WashoutParams:
    """A washout parameter set from ``path``: a washout YAML file (:func:`load_washout`) or a
    static agent file (JSON, ``"kind": "static"``, as ``washout-gym tune`` writes it), whose
    set is its ``params`` (SI) over the washout set of the env it was tuned in (its recorded
    ``env.files.reference``, relative to the agent file's folder; absent: the shipped
    reference set). So an env config can centre its action map, and its reward's shadow drive,
    on a tuned vector: ``reference: docs/results/agents/tuned.json`` (issue 18, item 2).

    The result's ``source`` is ``path`` itself (so provenance hashes the agent file)."""
    from washout_gym.envs.config.paths import resolve_path
    from washout_gym.envs.util.reading import read_json

    p = resolve_path(path, what="washout parameter file")
    if p.suffix.lower() != ".json":
        return load_washout(path)
    data = read_json(p, "static agent file", ConfigError)
    where = f"reference {str(path)!r}"
    if not isinstance(data, dict) or data.get("kind") != STATIC_AGENT_KIND or \
            not isinstance(data.get("params"), dict):
        raise ConfigError(f"{where}: a JSON reference must be a static agent file ('kind': "
                          f"'static' with a 'params' mapping, as `washout-gym tune` writes "
                          f"best.json); allowed otherwise: a washout YAML file")
    def sub(d: dict, key: str) -> dict:
        v = d.get(key)
        return v if isinstance(v, dict) else {}

    rec = sub(sub(sub(data, "env"), "files"), "reference")
    base_path = rec.get("path", "pkg:washout/reference_spms.yaml")
    base = load_washout(resolve_path(str(base_path), p.parent, what="washout parameter file",
                                     where=f"{where}: env.files.reference"))
    changes: dict[str, float] = {}
    for k, v in data["params"].items():
        if k not in PARAM_INDEX:
            raise ConfigError(f"{where}: params key {k!r} is not a washout parameter; "
                              f"allowed: {list(PARAM_NAMES)}")
        lo, hi = PARAM_BOUNDS[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= float(v) <= hi:
            raise ConfigError(f"{where}: params.{k} = {v!r} is not allowed; expected a number "
                              f"in [{lo:g}, {hi:g}]")
        changes[k] = float(v)
    out = base.replace(**changes)
    from washout_gym.envs.config.paths import canonical_path

    return WashoutParams(str(data.get("name") or "static"), out.values, canonical_path(p))
