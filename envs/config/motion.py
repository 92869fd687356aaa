"""Motion-base data: the six axes, per-axis limits, the SPMS (seed Tables 2 and 3) and the
FSAA's own provisional limits (seed Table 1), SI (lengths converted from the file's declared
``length_unit`` with 1 ft = 0.3048 m exactly)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from washout_gym.envs.config.reader import Reader, load_yaml
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.units import LENGTH_UNITS

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
"""The six motion axes. Translations x, y, z [m] in the simulator frame S (z up); rotations
roll, pitch, yaw [rad] (the Euler angles phi, theta, psi)."""


@dataclass(frozen=True)
class AxisLimits:
    """Symmetric +- limits per axis (order :data:`AXES`).

    position [m, m, m, rad, rad, rad]; velocity [m/s ..., rad/s ...];
    acceleration [m/s² ..., rad/s² ...].
    """

    position: tuple[float, ...]
    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(position, velocity, acceleration)`` limits as ``(6,)`` arrays (units as above)."""
        return (np.array(self.position), np.array(self.velocity), np.array(self.acceleration))


def _read_axis_limits(r: Reader, length_scale: float) -> AxisLimits:
    scale = np.array([length_scale] * 3 + [1.0] * 3)
    vals = {}
    for k in ("position", "velocity", "acceleration"):
        vals[k] = tuple(float(v) for v in
                        np.array(r.vector(k, 6, 0.0, lo_open=True)) * scale)
    r.finish()
    return AxisLimits(**vals)


@dataclass(frozen=True, eq=False)
class HexapodGeometry:
    """Six-post geometry (seed Table 3), SI.

    upper: ``(6, 3)`` upper attach points A_i,m [m, moving frame: x fwd, y right, z down].
    lower: ``(6, 3)`` lower attach points B_i [m, fixed frame: x fwd, y right, z down].
    leg_min, leg_max: actuator length limits [m]. neutral_height: z* [m], the height of the
    moving-frame origin above the fixed-frame origin at neutral.

    The arrays are read-only copies; two geometries are equal when every number is, and a
    geometry hashes by its numbers (so the configs holding it compare and hash too).
    """

    upper: np.ndarray
    lower: np.ndarray
    leg_min: float
    leg_max: float
    neutral_height: float

    def __post_init__(self) -> None:
        for name in ("upper", "lower"):
            a = np.array(getattr(self, name), dtype=np.float64, copy=True)
            if a.shape != (6, 3):
                raise ConfigError(f"HexapodGeometry.{name} must have shape (6, 3), got "
                                  f"{a.shape}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    def _key(self) -> tuple[bytes, bytes, float, float, float]:
        return (self.upper.tobytes(), self.lower.tobytes(), float(self.leg_min),
                float(self.leg_max), float(self.neutral_height))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HexapodGeometry):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def neutral_leg_lengths(self) -> np.ndarray:
        """Leg lengths [m] at the neutral pose (R = (0, 0, -z*), T = I)."""
        R = np.array([0.0, 0.0, -self.neutral_height])
        return np.linalg.norm(self.upper - self.lower + R, axis=1)


def stroke_margin(length: float, leg_min: float, leg_max: float) -> float:
    """Distance [m] of a leg of ``length`` [m] to the nearer end of its stroke
    ``[leg_min, leg_max]`` [m], min(L - L_min, L_max - L): the one definition of "inside the
    stroke" (margin >= 0). Plain arithmetic, so that the physics compiles this same function
    (:func:`washout_gym.envs.physics.hexapod.leg_margin`) and the config reader checks the
    neutral pose with it."""
    return min(length - leg_min, leg_max - length)


@dataclass(frozen=True)
class SPMSConfig:
    """The synergistic six-post motion system emulated on the FSAA (seed Tables 2 and 3)."""

    name: str
    geometry: HexapodGeometry
    limits: AxisLimits
    source: str = ""


@dataclass(frozen=True)
class FSAAConfig:
    """The FSAA's own per-axis limits (seed Table 1; provisional, see the file)."""

    name: str
    provisional: bool
    limits: AxisLimits
    source: str = ""


def _length_scale(r: Reader) -> float:
    unit = r.choice("length_unit", sorted(LENGTH_UNITS))
    return LENGTH_UNITS[unit]


def load_spms(path: str | Path = "pkg:spms.yaml") -> SPMSConfig:
    """Read the SPMS motion base (joint geometry, leg stroke, neutral height, per-axis
    limits) from the YAML ``path``, lengths converted to metres; a :class:`ConfigError` also
    if ``leg_min >= leg_max`` or a leg of the neutral pose is outside the stroke."""
    data, src = load_yaml(path)
    r = Reader(data, src)
    name = r.str("name")
    r.str("description", default="")
    scale = _length_scale(r)
    g = r.sub("geometry")
    upper = g.matrix("upper", 6, 3) * scale
    lower = g.matrix("lower", 6, 3) * scale
    leg_min = g.float("leg_min", 0.0, lo_open=True) * scale
    leg_max = g.float("leg_max", 0.0, lo_open=True) * scale
    z_star = g.float("neutral_height", 0.0, lo_open=True) * scale
    if leg_min >= leg_max:
        raise ConfigError(f"{src}: key 'geometry.leg_min': value {leg_min / scale!r} must be "
                          f"below geometry.leg_max = {leg_max / scale!r}")
    g.finish()
    limits = _read_axis_limits(r.sub("limits"), scale)
    r.finish()
    geom = HexapodGeometry(upper, lower, leg_min, leg_max, z_star)
    legs = geom.neutral_leg_lengths()
    bad = [i for i, length in enumerate(legs)
           if not stroke_margin(float(length), leg_min, leg_max) > 0.0]
    if bad:
        raise ConfigError(
            f"{src}: key 'geometry': the neutral pose puts leg(s) {[int(i) + 1 for i in bad]} "
            f"at {[round(float(legs[i] / scale), 4) for i in bad]} (file units), outside the "
            f"stroke ({leg_min / scale:g}, {leg_max / scale:g}); allowed: a geometry whose "
            f"neutral legs are strictly inside [leg_min, leg_max]")
    return SPMSConfig(name, geom, limits, src)


def load_fsaa(path: str | Path = "pkg:fsaa.yaml") -> FSAAConfig:
    """Read the FSAA's per-axis limits (:class:`FSAAConfig`) from the YAML ``path``, lengths
    converted to metres."""
    data, src = load_yaml(path)
    r = Reader(data, src)
    name = r.str("name")
    r.str("description", default="")
    provisional = r.bool("provisional")
    scale = _length_scale(r)
    limits = _read_axis_limits(r.sub("limits"), scale)
    r.finish()
    return FSAAConfig(name, provisional, limits, src)
