"""The Stable-Baselines3 algorithms washout-gym trains and loads, by name.

One table for the trainer (which ``algo`` a config may name), the checkpoint reader (which class
rebuilds a model) and the SB3 agent. SB3 (and sb3-contrib, for RecurrentPPO) is imported only
when a class is asked for (~1.5 s).
"""

from __future__ import annotations

from typing import Any

from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.text import quote

ALGORITHMS: tuple[str, ...] = ("ppo", "sac", "td3", "recurrent_ppo")
"""SB3 algorithms the project trains and loads (``recurrent_ppo``: sb3-contrib's RecurrentPPO,
an LSTM policy)."""

RECURRENT: tuple[str, ...] = ("recurrent_ppo",)
"""Algorithms whose policy carries a state (an LSTM's) from one decision to the next."""

POLICY_ALIASES: dict[str, str] = {"ppo": "MlpPolicy", "sac": "MlpPolicy", "td3": "MlpPolicy",
                                  "recurrent_ppo": "MlpLstmPolicy"}
"""The SB3 policy alias each algorithm is built with."""


def algorithm_class(algo: str) -> Any:
    """The SB3 class for ``algo`` (imports SB3 lazily: it costs ~1.5 s)."""
    if algo not in ALGORITHMS:
        raise CheckpointError(f"unknown algorithm {quote(algo)}; allowed: {list(ALGORITHMS)}")
    if algo == "recurrent_ppo":
        import sb3_contrib

        return sb3_contrib.RecurrentPPO
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
