"""Configuration as validated data (STYLE: typed, frozen, strict).

One module per kind of data, all read through the strict :class:`Reader`:

============================  ==============================================================
``reader``                    the shipped configs folder, path resolution, :class:`Reader`
``motion``                    axes, per-axis limits, SPMS geometry and limits, FSAA limits
``washout``                   the washout parameter vector (names, order, bounds), named sets
``perception``                vestibular-model constants and thresholds
``sim``                       how one sim step is run (:class:`SimConfig`, the ``sim:`` mapping)
``env``                       the environment's configuration (:class:`EnvConfig`)
============================  ==============================================================

The names below are re-exported here, so ``from washout_gym.envs.config import SimConfig``
works; each is defined in exactly one of the modules above.
"""

from washout_gym.envs.config.env import (
    OVERRIDE_KEYS,
    SPLITS,
    TERMINATION_EVENTS,
    ActionParameter,
    EnvConfig,
    RewardWeights,
    load_env_config,
    read_env_config,
)
from washout_gym.envs.config.motion import (
    AXES,
    AxisLimits,
    FSAAConfig,
    HexapodGeometry,
    SPMSConfig,
    load_fsaa,
    load_spms,
)
from washout_gym.envs.config.perception import PerceptionConfig, load_perception
from washout_gym.envs.config.reader import Reader, config_root, load_yaml, resolve_config_path
from washout_gym.envs.config.sim import BASES, LIMIT_METHODS, SimConfig, read_sim_config
from washout_gym.envs.config.washout import (
    PARAM_BOUNDS,
    PARAM_INDEX,
    PARAM_NAMES,
    WashoutParams,
    load_washout,
)

__all__ = [
    "AXES", "BASES", "LIMIT_METHODS", "OVERRIDE_KEYS", "PARAM_BOUNDS", "PARAM_INDEX",
    "PARAM_NAMES", "SPLITS", "TERMINATION_EVENTS", "ActionParameter", "AxisLimits",
    "EnvConfig", "FSAAConfig", "HexapodGeometry", "PerceptionConfig", "Reader",
    "RewardWeights", "SPMSConfig", "SimConfig", "WashoutParams", "config_root",
    "load_env_config", "load_fsaa", "load_perception", "load_spms", "load_washout",
    "load_yaml", "read_env_config", "read_sim_config", "resolve_config_path",
]
