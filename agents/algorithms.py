"""The Stable-Baselines3 algorithms washout-gym trains and loads, by name.

One table for the trainer (which ``algo`` a config may name), the checkpoint reader (which class
rebuilds a model) and the SB3 agent. SB3 is imported only when a class is asked for (~1.5 s).
"""

from __future__ import annotations

from typing import Any

from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.text import quote

ALGORITHMS: tuple[str, ...] = ("ppo", "sac", "td3")
"""SB3 algorithms the project trains and loads."""


def algorithm_class(algo: str) -> Any:
    """The SB3 class for ``algo`` (imports SB3 lazily: it costs ~1.5 s)."""
    import stable_baselines3 as sb3

    classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}
    if algo not in classes:
        raise CheckpointError(f"unknown algorithm {quote(algo)}; allowed: {list(ALGORITHMS)}")
    return classes[algo]
