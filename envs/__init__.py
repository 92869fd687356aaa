"""washout_gym.envs: the physics core (FSAA washout, SPMS emulation, perception, metrics),
the aircraft-motion scenarios and the Gymnasium environments built on them.

Importing this package registers the environment ids (see :mod:`washout_gym.envs.registration`).
"""

from washout_gym.envs.util.errors import ConfigError, ScenarioError, WashoutGymError

__all__ = ["ConfigError", "ScenarioError", "WashoutGymError"]

from washout_gym.envs.registration import ENV_IDS, EnvHorizon, register_envs  # noqa: E402

register_envs()
__all__ += ["ENV_IDS", "EnvHorizon"]
