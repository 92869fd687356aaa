"""Every environment id, registered in one place.

Use the ids with their module prefix, which makes Gymnasium import this package itself (also in
subprocesses and other RL libraries): ``gym.make("washout_gym.envs:SPMSWashout-v0")``,
``gym.make_vec("washout_gym.envs:SPMSWashout-v0", num_envs=16,
vectorization_mode="vector_entry_point")``.

``gym.make(id, max_episode_steps=N)``: Gymnasium consumes that keyword itself (the env's own
``max_episode_steps`` override cannot pass through ``gym.make`` under that name) and wraps the
env in its ``TimeLimit``, which truncates outside the env: that step carries no
``episode_metrics``, and the env itself would go on if stepped after it. (The ids cannot carry a
wrapper that fixes this: Gymnasium refuses ``additional_wrappers`` for
``make_vec(..., vectorization_mode="vector_entry_point")``.) To have N reach the env's own
horizon, wrap the made env in :class:`EnvHorizon`: ``EnvHorizon(gym.make(id,
max_episode_steps=N))``; then the env truncates at step N itself, reports the episode's metrics,
and a step after the end raises until ``reset``. The native vector env takes
``gym.make_vec(id, num_envs, vectorization_mode="vector_entry_point", max_episode_steps=N)`` as
its own horizon directly. Both behaviours are tested (tests/test_trust_env.py).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import register, registry

ENTRY_POINT = "washout_gym.envs.washout_env:WashoutTuningEnv"
VECTOR_ENTRY_POINT = "washout_gym.envs.vector_env:WashoutTuningVectorEnv"

VARIANTS: dict[str, tuple[str, str]] = {
    "SPMSWashout-v0": ("pkg:env/spms.yaml",
                       "the seed's scheme: FSAA washout driving the emulated SPMS (default)"),
    "FSAAWashout-v0": ("pkg:env/fsaa.yaml", "the FSAA on its own provisional limits (Table 1)"),
    "SPMSWashoutStatic-v0": ("pkg:env/spms_static.yaml",
                             "static tuning: one action per scenario, one step per episode"),
}
"""Registered ids -> (shipped env config, what it is)."""

ENV_IDS: tuple[str, ...] = tuple(f"washout_gym.envs:{name}" for name in VARIANTS)


class EnvHorizon(gym.Wrapper, gym.utils.RecordConstructorArgs):  # type: ignore[type-arg]
    """Hands the ``max_episode_steps`` of a Gymnasium ``TimeLimit`` below it (read from the
    wrapped env's public ``spec``) to the env's own horizon at every reset (see the module
    docstring). Transparent otherwise."""

    def __init__(self, env: gym.Env) -> None:  # type: ignore[type-arg]
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def reset(self, **kwargs: Any) -> Any:
        """Cap the env's horizon at the ``TimeLimit``'s ``max_episode_steps`` (if any), then reset
        the wrapped env with ``kwargs``."""
        spec = self.env.spec
        limit = None if spec is None else spec.max_episode_steps
        if limit is not None:
            self.env.unwrapped.cap_horizon(int(limit))  # type: ignore[attr-defined]
        return self.env.reset(**kwargs)



def register_envs() -> None:
    """Register every id of :data:`VARIANTS` with Gymnasium (single and vector entry points),
    skipping ids already registered."""
    for name, (config, _) in VARIANTS.items():
        if name in registry:
            continue
        register(
            id=name,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            kwargs={"config": config},
            # episodes end inside the env at the scenario's end (no TimeLimit needed)
            max_episode_steps=None,
        )
