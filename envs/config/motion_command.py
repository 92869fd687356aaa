"""The ``motion_command:`` mapping of an env config: the motion-command action mode
(docs/physics.md §8.8; the physics in :mod:`washout_gym.envs.physics.motion_command`).

Keys (all optional; SI after reading, the unit in the key's name where it is not SI):

========================================  ========================================================
``mode``                                  ``none`` (default), ``residual`` or ``direct``
``parameters``                            residual mode: the action keeps the washout-parameter
                                          part (true, default) or is the residual part only
``tilt_max_deg``                          residual: the residual tilt at a = +-1 [deg] (10)
``tilt_rate_limit_deg_s``                 residual: its rate limit (roll, pitch) [deg/s]; default
                                          the canal thresholds of the env's perception config
``translation_max_m``                     residual: the translational offset (x, y, z) at a = +-1
                                          [m, S frame]; absent: no translational residual
``translation_rate_limit_m_s``            its velocity limit (x, y, z) [m/s] (0.5 each)
``translation_accel_limit_m_s2``          its acceleration limit (x, y, z) [m/s²]; default the
                                          otolith thresholds of the perception config
``accel_scale``                           direct: the commanded acceleration at a = +-1, x'', y'',
                                          z'' [m/s², S frame], phi'', theta'', psi'' [rad/s²];
                                          default the motion base's acceleration limits
========================================  ========================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from washout_gym.envs.config.reader import Reader
from washout_gym.envs.config.sim import SimConfig
from washout_gym.envs.util.errors import ConfigError

MODES: tuple[str, ...] = ("none", "residual", "direct")
"""The motion-command modes (:mod:`washout_gym.envs.physics.motion_command`), in the order of
its record's ``mode`` code."""

RESIDUAL_NAMES = ("residual_roll", "residual_pitch")
"""Names of the residual tilt's action entries (phi, theta) [rad at a = +-1: ``tilt_max``]."""
TRANSLATION_NAMES = ("residual_x", "residual_y", "residual_z")
"""Names of the translational residual's action entries [m, S frame]."""
DIRECT_NAMES = ("accel_x", "accel_y", "accel_z", "accel_roll", "accel_pitch", "accel_yaw")
"""Names of the direct mode's action entries [m/s², S frame; rad/s², Euler angles]."""

_RESIDUAL_KEYS = ("tilt_max_deg", "tilt_rate_limit_deg_s", "translation_max_m",
                  "translation_rate_limit_m_s", "translation_accel_limit_m_s2")


@dataclass(frozen=True)
class MotionCommand:
    """A motion-command action mode, SI (module docstring).

    mode: one of :data:`~washout_gym.envs.physics.motion_command.MODES`. parameters: the action
    keeps its washout-parameter part (``none``: always; ``direct``: never). tilt_max [rad];
    tilt_rate (phi, theta) [rad/s]; translation_max (x, y, z) [m] or None; translation_rate
    [m/s], translation_accel [m/s²]; accel_scale (6) [m/s², rad/s²] or None (the base's
    acceleration limits).
    """

    mode: str = "none"
    parameters: bool = True
    tilt_max: float = math.radians(10.0)
    tilt_rate: tuple[float, float] = (0.0, 0.0)
    translation_max: tuple[float, float, float] | None = None
    translation_rate: tuple[float, float, float] = (0.5, 0.5, 0.5)
    translation_accel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_scale: tuple[float, ...] | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the motion part's action entries, in order."""
        if self.mode == "residual":
            return RESIDUAL_NAMES + (TRANSLATION_NAMES if self.translation_max else ())
        if self.mode == "direct":
            return DIRECT_NAMES
        return ()

    @property
    def size(self) -> int:
        """The motion part's action entries."""
        return len(self.names)

    @property
    def columns(self) -> tuple[int, ...]:
        """Each motion entry's index in the 6-axis target (x, y, z, phi, theta, psi)."""
        if self.mode == "residual":
            return (3, 4) + ((0, 1, 2) if self.translation_max else ())
        return (0, 1, 2, 3, 4, 5) if self.mode == "direct" else ()

    def scales(self, accel_limits: tuple[float, ...]) -> tuple[float, ...]:
        """The SI value of each motion entry at a = 1 (direct: ``accel_scale``, else the base's
        ``accel_limits`` (6) [m/s², rad/s²])."""
        if self.mode == "residual":
            return (self.tilt_max, self.tilt_max) + (self.translation_max or ())
        if self.mode == "direct":
            return tuple(self.accel_scale or accel_limits)
        return ()


def read_motion_command(r: Reader, sim: SimConfig) -> MotionCommand:
    """The ``motion_command:`` mapping read by ``r`` (module docstring); ``sim`` gives the
    perception thresholds the defaults come from."""
    mode = r.choice("mode", MODES, default="none")
    if mode != "residual":
        for k in (*_RESIDUAL_KEYS, *(("parameters",) if mode == "direct" else ())):
            if r.has(k):
                raise ConfigError(f"{r.source}: key '{r.prefix}{k}': only allowed with "
                                  f"'{r.prefix}mode: residual' (mode is {mode!r})")
    if mode != "direct" and r.has("accel_scale"):
        raise ConfigError(f"{r.source}: key '{r.prefix}accel_scale': only allowed with "
                          f"'{r.prefix}mode: direct' (mode is {mode!r})")
    if mode == "none":
        r.finish()
        return MotionCommand()
    if mode == "direct":
        scale = r.vector("accel_scale", 6, 0.0, 1e3, lo_open=True, default=None) \
            if r.has("accel_scale") else None
        r.finish()
        return MotionCommand("direct", False, accel_scale=scale)
    per = sim.perception
    parameters = r.bool("parameters", default=True)
    tilt_max = math.radians(r.float("tilt_max_deg", 0.0, 45.0, lo_open=True, default=10.0))
    rate_deg = r.vector("tilt_rate_limit_deg_s", 2, 0.0, 90.0, lo_open=True,
                        default=[math.degrees(x) for x in per.canal_threshold[:2]])
    tmax = r.vector("translation_max_m", 3, 0.0, 10.0, lo_open=True, default=None) \
        if r.has("translation_max_m") else None
    if tmax is None:
        for k in ("translation_rate_limit_m_s", "translation_accel_limit_m_s2"):
            if r.has(k):
                raise ConfigError(f"{r.source}: key '{r.prefix}{k}': needs "
                                  f"'{r.prefix}translation_max_m' (the translational residual)")
    trate = r.vector("translation_rate_limit_m_s", 3, 0.0, 10.0, lo_open=True,
                     default=[0.5, 0.5, 0.5])
    taccel = r.vector("translation_accel_limit_m_s2", 3, 0.0, 100.0, lo_open=True,
                      default=list(per.otolith_threshold))
    r.finish()
    return MotionCommand(
        "residual", parameters, tilt_max,
        (math.radians(rate_deg[0]), math.radians(rate_deg[1])),
        None if tmax is None else (tmax[0], tmax[1], tmax[2]),
        (trate[0], trate[1], trate[2]), (taccel[0], taccel[1], taccel[2]))


__all__ = ["DIRECT_NAMES", "MODES", "MotionCommand", "RESIDUAL_NAMES", "TRANSLATION_NAMES",
           "read_motion_command"]
