"""The native vector environment: N members on one batched core (no Python loop over members
in the step), Gymnasium's NEXT_STEP autoreset.

Equal, member for member, to N single :class:`~washout_gym.envs.washout_env.WashoutTuningEnv`
seeded ``seed, seed + 1, ...`` (tested): both run :class:`~washout_gym.envs.episodes.EpisodeBatch`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from washout_gym.envs.config.env import EnvConfig, load_env_config
from washout_gym.envs.episodes import INFO_COLUMNS, EpisodeBatch
from washout_gym.envs.reset_options import check_seed, scenario_options
from washout_gym.envs.util.errors import ConfigError


class WashoutTuningVectorEnv(VectorEnv):
    """``num_envs`` washout-tuning episodes advanced together.

    Args:
        num_envs: number of members N.
        config, overrides: as :class:`~washout_gym.envs.washout_env.WashoutTuningEnv`.
        max_episode_steps: horizon cap in agent steps (as ``gym.make_vec`` passes it); None or
            0 = the scenario's end.

    Autoreset: NEXT_STEP (Gymnasium's default). After a member's episode ends, its next
    ``step`` resets it (the action is ignored) and returns the first observation with reward 0
    and the info of a fresh episode (every entry 0, ``min_margin_m`` +inf: no sim step yet).
    ``reset(seed=s)`` seeds member i with ``s + i``; ``options={"scenario": NAME}`` (or a list
    of N names) picks the scenarios.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, config: Any = None,
                 max_episode_steps: int | None = None, render_mode: str | None = None,
                 **overrides: Any) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ConfigError("the native vector env does not render; use the single env "
                              "(render_mode='rgb_array' or 'human')")
        if max_episode_steps:
            overrides["max_episode_steps"] = int(max_episode_steps)
        self.cfg: EnvConfig = load_env_config(config, **overrides)
        self.num_envs = num_envs
        self.batch = EpisodeBatch(self.cfg, num_envs)
        self.single_action_space = self.batch.action_space
        self.single_observation_space = self.batch.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.render_mode = None
        self._rngs = [seeding.np_random(None)[0] for _ in range(num_envs)]
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._reset_once = False
        # the validated actions' arrays, reused by every step (``clipped`` excepted, which the
        # step's info returns), as the SB3 adapter does: no five new arrays per step
        self._valid = None if self.batch.motion_actions is not None else \
            self.batch.actions.buffers(num_envs)

    def _pick(self, idx: NDArray[np.intp], names: list[str | None] | None) -> list[str]:
        out = []
        for j, i in enumerate(idx):
            n = None if names is None else names[j]
            out.append(n if n is not None else self.batch.draw_scenario(self._rngs[i]))
        return out

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every member (Gymnasium's vector API, NEXT_STEP autoreset): ``seed`` an int
        (member i gets ``seed + i``) or one per member; ``options={"scenario": ...}`` one name
        for all or one per member (None: drawn). Returns the observations and
        ``{"scenario": names}``."""
        if seed is not None:
            for s in seed if isinstance(seed, (list, tuple)) else [seed]:
                check_seed(s)  # Gymnasium's own check (a bool refused), as the single env's
            seeds = seed if isinstance(seed, (list, tuple)) else [seed + i for i in
                                                                 range(self.num_envs)]
            if len(seeds) != self.num_envs:
                raise ConfigError(f"reset(seed=list) needs {self.num_envs} seeds, got "
                                  f"{len(seeds)}")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        names = scenario_options(options, self.num_envs)
        idx = np.arange(self.num_envs)
        picked = self._pick(idx, names)
        self.batch.reset_members(idx, picked)
        self._autoreset[:] = False
        self._reset_once = True
        return self.batch.observe(), {"scenario": np.array(picked, dtype=object)}

    def step(self, actions: Any) -> tuple[NDArray[np.float32], NDArray[np.float64],
                                          NDArray[np.bool_], NDArray[np.bool_],
                                          dict[str, Any]]:
        """Step every member with ``actions`` ``(num_envs, d)``: ``(obs, reward, terminated,
        truncated, info)``. NEXT_STEP autoreset: a member whose episode ended in the previous call
        is reset in this one, and its reward, flags and info are a fresh episode's (it flew
        nothing); a :class:`RuntimeError` before :meth:`reset`."""
        if not self._reset_once:
            raise RuntimeError("WashoutTuningVectorEnv.step() called before reset()")
        into = None if self._valid is None else \
            self._valid._replace(clipped=np.empty(self.num_envs, dtype=np.int64))
        v = self.batch.validate_actions(actions, into)
        idx = np.flatnonzero(self._autoreset)
        names = self._pick(idx, None) if idx.size else []
        if idx.size:
            # members whose episode ended last step restart now: reset them before the
            # batched step (so they read valid scenario samples), and again after it (so the
            # step they were carried through leaves no trace).
            self.batch.reset_members(idx, names)
        out = self.batch.step(v)
        reward, terminated, truncated = out.reward, out.terminated, out.truncated
        obs = out.obs
        info: dict[str, Any] = dict(out.info)
        if idx.size:
            self.batch.reset_members(idx, names)
            # only the restarted members' rows change (out.obs is this step's own array)
            obs[idx] = self.batch.obs_map.observe(self.batch.state["signals"][idx])
            # a member reset in this step flew nothing: reward and info are a fresh
            # episode's (info and reward are views of the step's fresh info rows)
            out.info_rows[idx] = 0.0
            out.info_rows[idx, INFO_COLUMNS.index("min_margin_m")] = np.inf
            out.clipped[idx] = 0
            terminated[idx] = False
            truncated[idx] = False
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, info

    def resets_pending(self) -> NDArray[np.bool_]:
        """``(num_envs,)`` the members whose episode ended in the last step, which the next
        :meth:`step` resets (a copy)."""
        return self._autoreset.copy()

    def cancel_autoreset(self) -> None:
        """Forget which members' episodes ended in the last step, so the next :meth:`step`
        resets none of them (for diagnostics that put the batch back to a copied state)."""
        self._autoreset[:] = False

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release (no subprocesses or windows)."""
        pass
