"""Stable-Baselines3 ``VecEnv`` over the native batch, so SB3 trains on it directly.

SB3's VecEnv differs from Gymnasium's: ``step`` returns (obs, rewards, dones, infos) with a list
of per-member info dicts, autoreset happens in the same step (the last observation goes to
``info["terminal_observation"]``), and a truncation is flagged by ``info["TimeLimit.truncated"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from washout_gym.envs.config.env import EnvConfig, load_env_config
from washout_gym.envs.episodes import EpisodeBatch
from washout_gym.envs.reset_options import check_seed, scenario_option


class WashoutSB3VecEnv(VecEnv):
    """``num_envs`` members on one batched core, in SB3's VecEnv protocol.

    Member i draws its scenarios from its own generator, seeded ``seed + i`` by :meth:`seed`
    (SB3 calls it before the first reset).
    """

    def __init__(self, num_envs: int = 1, config: Any = None, **overrides: Any) -> None:
        self.cfg: EnvConfig = load_env_config(config, **overrides)
        self.batch = EpisodeBatch(self.cfg, num_envs)
        self.render_mode = None
        super().__init__(num_envs, self.batch.observation_space, self.batch.action_space)
        self._rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        self._actions: np.ndarray | None = None
        self._reset_once = False
        # the validated actions' arrays, reused by every step (nothing keeps them past it)
        self._valid = None if self.batch.motion_actions is not None else \
            self.batch.actions.buffers(num_envs)

    def _pick(self, idx: np.ndarray) -> list[str]:
        return [self.batch.draw_scenario(self._rngs[i]) for i in idx]

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed member i with ``seed + i`` at the next :meth:`reset` (None: a random base seed,
        as SB3 draws one). A seed that is not None or a non-negative int (a bool neither) is
        refused here, with Gymnasium's own seed error as the native vector env's
        ``reset(seed=...)`` gives, not a bare TypeError from ``seed + i`` or one at the reset."""
        check_seed(seed)  # as the native vector env's reset
        return super().seed(seed)

    def reset(self) -> np.ndarray:
        """Reset every member; seeds given by :meth:`seed` (member i gets ``seed + i``) and
        options (``{"scenario": NAME}``) given by :meth:`set_options` apply once."""
        for i, s in enumerate(self._seeds):
            if s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
        idx = np.arange(self.num_envs)
        names = self._pick(idx)
        for i, opt in enumerate(self._options):
            name = scenario_option(opt or None)
            if name is not None:
                names[i] = name
        self._reset_seeds()
        self._reset_options()
        self.batch.reset_members(idx, names)
        self._reset_once = True
        return self.batch.observe()

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions ``(num_envs, d)`` for the next :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every member with the stored actions (SB3's VecEnv contract; a first call resets
        first): ``(obs, rewards, dones, infos)``. A member whose episode ended is reset at once on a
        newly drawn scenario; its info holds the last observation (``terminal_observation``),
        ``TimeLimit.truncated`` and the episode's metrics."""
        if not self._reset_once:
            self.reset()
        v = self.batch.validate_actions(np.asarray(self._actions).reshape(self.num_envs, -1),
                                        self._valid)
        out = self.batch.step(v)
        dones = out.terminated | out.truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        obs = out.obs
        idx = np.flatnonzero(dones)
        if idx.size:
            ended = self.batch.episode_metrics_of(idx)
            for j, i in enumerate(idx.tolist()):
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(out.truncated[i] and not
                                                       out.terminated[i])
                infos[i]["episode_metrics"] = ended[j]
            self.batch.reset_members(idx, self._pick(idx))
            # only the restarted members' rows change (obs is this step's own array)
            obs[idx] = self.batch.obs_map.observe(self.batch.state["signals"][idx])
        return obs, out.reward.astype(np.float32), dones, infos

    def close(self) -> None:
        """Nothing to release (no subprocesses or windows)."""
        pass

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """This vec env's attribute ``attr_name``, once per member of ``indices`` (the members
        share one batch)."""
        return [getattr(self, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set this vec env's attribute ``attr_name`` (shared by every member)."""
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call this vec env's method ``method_name`` once per member of ``indices``; the results
        as a list."""
        return [getattr(self, method_name)(*method_args, **method_kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """False for every member of ``indices``: the members are not Gymnasium envs, so none is
        wrapped."""
        return [False] * len(list(self._get_indices(indices)))
