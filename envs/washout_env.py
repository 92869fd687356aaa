"""The Gymnasium environment: online tuning of the FSAA washout on the emulated SPMS.

The env module only assembles and translates (:mod:`washout_gym.envs.episodes`); the physics
lives in :mod:`washout_gym.envs.physics.core` and below.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config.env import EnvConfig, load_env_config
from washout_gym.envs.episodes import INFO_COLUMNS, INFO_ITEMS, EpisodeBatch
from washout_gym.envs.reset_options import check_seed, scenario_option

_REWARD, _TERM, _TRUNC = (INFO_COLUMNS.index(k) for k in ("reward", "terminated", "truncated"))


class WashoutTuningEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """
    ## Description

    A pilot flies a manoeuvre (a *scenario*: pilot-station specific force and body rates of an
    aircraft, docs/physics.md §7). The FSAA classical washout of the 1977 NASA-Ames report (seed
    section 3) turns it into motion commands for a simulator cab; the commands are limited by
    the emulated synergistic six-post motion system (seed section 5: limits predicted from the
    leg lengths, parabolic velocity envelope, acceleration limits, plus a stroke guard), or by
    the FSAA's own limits in the ``FSAAWashout-v0`` variant. The agent sets the washout's
    gains, break frequencies and residual-tilt settings every ``decision_interval`` (0.1 s by
    default; the physics runs at 0.01 s). It is rewarded for making what the pilot would
    perceive in the simulator (semicircular canals and otoliths, docs/physics.md §6) match what
    they would perceive in the aircraft, without hitting the motion base's limits.

    ## Action Space

    ``Box(-1, 1, (d,), float32)``, one entry per exposed washout parameter (config ``action``;
    by default d = 15: gain_x/y/z, omega_x/y/z, gain_roll/pitch/yaw, omega_roll/pitch/yaw,
    gain_tilt, omega_tilt, tilt_rate_max). The mapping is residual around the reference drive:
    ``a = 0`` gives exactly the reference parameter set, ``a = -1`` / ``+1`` the low / high end
    of the configured range (piecewise linear; log scale for frequencies). A NaN, infinite,
    wrongly shaped or non-numeric action raises :class:`~washout_gym.envs.util.errors.ActionError`;
    out-of-range entries are clipped and counted in ``info["clipped_actions"]``.

    With an ``action_bank`` (a ``bank.json`` of ``washout-gym tune --bank``: K static vectors,
    each tuned for one context), the action is ``Box(-1, 1, (K,), float32)`` instead and d = K:
    the parameters in force are the blend ``sum_k w_k v_k`` of the bank's vectors (in the
    action coordinates above) with weights ``w = softmax(temperature * a)``
    (:class:`~washout_gym.envs.action.BankActions`).

    With ``motion_command: {mode: residual}`` the action is followed by a residual tilt
    (``residual_roll``, ``residual_pitch`` [a = +-1: ``tilt_max_deg``]) and optionally a residual
    position (``residual_x/y/z`` [m, S frame]) added to the washout's command before the limiter
    and the stroke guard, rate-limited (a = 0 there is the base drive bit for bit); with
    ``mode: direct`` the action is the cab's commanded acceleration (6 entries, [m/s², S frame;
    rad/s²] at a = +-1: the base's acceleration limits), which replaces the washout's command.
    docs/physics.md §8.8.

    ## Observation Space

    ``Box(-10, 10, (72 + d,), float32)``; every entry is clipped to [-10, 10]. This is the default,
    every block; an env config's ``observation: {blocks: [...]}`` keeps only the blocks it names
    (by their signal names, :data:`~washout_gym.envs.config.observation.BLOCK_NAMES`). Nothing in it
    depends on the flight's future (its length, end, family or name).

    | index        | meaning                                                   | unit   | normalisation          |
    |--------------|-----------------------------------------------------------|--------|------------------------|
    | 0-2          | aircraft specific force now, minus upright 1 g (x, y, z)  | m/s²   | / (0.5 g)              |
    | 3-5          | aircraft body rate now (p, q, r)                          | rad/s  | / 0.35                 |
    | 6-11         | perceived aircraft cue (fx, fy, fz, p, q, r)              | SI     | / (10 x threshold)     |
    | 12-17        | cab pose x, y, z (S frame, z up), phi, theta, psi         | m, rad | / position limit       |
    | 18-23        | cab velocity (S frame), Euler rates                       | m/s, rad/s | / velocity limit   |
    | 24-29        | leg margins to the stroke (FSAA: axis margins)            | m      | / half stroke (limit)  |
    | 30-35        | predicted translational limits: x-, y-, z-, x+, y+, z+    | m      | / Table 2 limit        |
    | 36 .. 35+d   | current washout parameters as actions                     | -      | in [-1, 1]             |
    | 36+d .. 41+d | last interval's RMS perceived error per channel           | -      | / (5 x threshold)      |
    | 42+d .. 71+d | aircraft-cue context per channel (fx..r): levels of 4 bands (periods < 3 s .. ~3 min) and the sustained level (envs/cue_features.py) | - | log(1 + rms / threshold), asinh(level / threshold), / 3 |

    ## Rewards

    Minus the weighted mean squared threshold-normalised perceived error over the interval,
    minus penalties for envelope hits, (heavier) stroke-guard activations and stroke
    violations, minus a small action-change penalty (:mod:`washout_gym.envs.reward`; weights in
    the config). Every named term is in ``info`` as ``reward_<term>``, with the interval's raw
    fidelity metrics (``perceived_error_rms``, ``error_rms_<channel>``, ``false_cues``,
    ``min_margin_m``) and the limiter's counts (``envelope_hits``, ``guard_activations``,
    ``stroke_violations``). At the end of an episode ``info["episode_metrics"]`` holds the whole
    episode's metrics. ``reward.mode: shadow_log_ratio`` (or ``shadow_relative``) replaces the
    error term by the log-ratio of the interval's error to that of a *shadow* drive (the
    reference, or ``reward.shadow_params``) flown on the same scenario: every interval then
    counts by its relative change, as in the evaluation's headline.

    ## Starting State

    The cab at neutral and at rest, every filter state zero, the washout at the reference
    parameters, at the start of a scenario drawn by ``self.np_random`` from the configured pool
    (``scenarios.split`` / ``scenarios.names``; uniformly, or with ``scenarios.sampling:
    family`` a family uniformly and then one of its scenarios), or the one named by
    ``reset(options={"scenario": NAME})``.

    ## Episode End

    Termination on a configured unrecoverable event (``terminate_on``; default a stroke
    violation, which the stroke guard makes impossible unless it is switched off).
    Truncation at the end of the scenario (or ``max_episode_steps``), inside the env, so a
    library that builds the class directly, without ``TimeLimit``, still gets finite episodes.
    ``gym.make(id, max_episode_steps=N)`` is Gymnasium's ``TimeLimit``, outside the env (no
    ``episode_metrics`` at the step it truncates); wrap the made env in
    :class:`~washout_gym.envs.registration.EnvHorizon` to make N this horizon instead.
    In the static variant (``static: true``) one action sets the parameters for the whole
    scenario and the episode is one step long; that step *terminates* (a one-step, bandit-like
    episode has no future to bootstrap from).

    ## Arguments

    ``WashoutTuningEnv(config=None, render_mode=None, **overrides)``: ``config`` is a path or
    shipped name (``env/spms.yaml``, ``env/fsaa.yaml``, ``env/spms_static.yaml``), a mapping,
    or an :class:`~washout_gym.envs.config.env.EnvConfig`; ``overrides`` replace top-level keys
    of the config (``sim``, ``scenarios``, ``reward``, ``action``, ``decision_interval``,
    ``static``, ``terminate_on``, ``max_episode_steps``, ``reference``, ``observation``,
    ``action_bank``, ``motion_command``); an unknown key is a
    :class:`~washout_gym.envs.util.errors.ConfigError` naming the allowed ones. ``sim={"threads": N}``
    sets how many threads a large batch (the native vector env) is spread over; 0, the
    default, takes ``$WASHOUT_GYM_THREADS``, else every core; results do not depend on it.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, config: Any = None, render_mode: str | None = None,
                 **overrides: Any) -> None:
        self.cfg: EnvConfig = load_env_config(config, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            from washout_gym.envs.util.errors import ConfigError

            raise ConfigError(f"render_mode {render_mode!r} is not supported; allowed: "
                              f"{self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.batch = EpisodeBatch(self.cfg, 1)
        # a step's arrays, reused by every step (what it returns is copied out of them)
        self._buffers = (self.batch.actions.buffers(1),
                         np.empty((1, self.batch.obs_dim), dtype=np.float32),
                         np.empty((1, len(INFO_COLUMNS))))
        self.action_space = self.batch.action_space  # type: ignore[assignment]  # a float32 Box
        self.observation_space = self.batch.observation_space
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.cfg.decision_interval))}
        self._renderer: Any = None
        self._needs_reset = True
        self._history: list[np.ndarray] = []

    def cap_horizon(self, steps: int) -> None:
        """Cap episodes at ``steps`` agent steps from the next reset on (the smaller of this
        and the config's ``max_episode_steps``); how ``gym.make(id, max_episode_steps=N)``
        reaches the env (:class:`~washout_gym.envs.registration.EnvHorizon`)."""
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            from washout_gym.envs.util.errors import ConfigError

            raise ConfigError(f"max_episode_steps must be a positive integer, got {steps!r}")
        own = self.cfg.max_episode_steps
        cap = steps if own == 0 else min(own, steps)
        if cap != own:
            self.cfg = replace(self.cfg, max_episode_steps=cap)
            self.batch.cfg = self.cfg

    @property
    def scenario_names(self) -> list[str]:
        """The pool of scenarios episodes are drawn from."""
        return list(self.batch.pool)

    @property
    def scenario(self) -> str:
        """The scenario of the current episode."""
        return self.batch.bank.names[int(self.batch.scenario[0])]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode on the scenario of ``options={"scenario": NAME}``, else one drawn
        with the env's generator (seeded by ``seed``); returns the observation and
        ``{"scenario": name, "horizon": steps}``."""
        check_seed(seed)  # a bool refused too, as the vector envs do
        super().reset(seed=seed)
        name = scenario_option(options)
        if name is None:
            name = self.batch.draw_scenario(self.np_random)
        self.batch.reset_members(np.array([0]), [name])
        self._needs_reset = False
        self._history = []
        obs = self.batch.observe()[0]
        if self.render_mode == "human":
            self.render()
        return obs, {"scenario": name, "horizon": int(self.batch.horizon[0])}

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Apply one action (normalised washout parameters, or bank weights with an action
        bank; the class docstring) for the next decision interval: ``(obs, reward,
        terminated, truncated, info)``, the info's keys in the class docstring; a
        :class:`RuntimeError` before :meth:`reset` or after the episode ended."""
        if self._needs_reset:
            raise RuntimeError("WashoutTuningEnv.step() called before reset() (or after the "
                               "episode ended): call reset() first")
        # a batch of one; a str or None goes through unwrapped so the error message names it
        batched = action if action is None or isinstance(action, (str, bytes)) else \
            np.asarray(action)[None]
        b, (valid, obs, rows) = self.batch, self._buffers
        v = b.validate_actions(batched, valid)
        b.step_into(v, obs, rows)                     # overwrites the buffers
        row = rows[0].tolist()
        terminated, truncated = row[_TERM] != 0.0, row[_TRUNC] != 0.0
        info: dict[str, Any] = {k: row[i] for k, i in INFO_ITEMS}
        info["clipped_actions"] = int(v.clipped[0])
        info["scenario"] = b.bank.names[b.scenario[0]]
        if self.render_mode is not None:
            self._history.append(self._trace_row())
        if terminated or truncated:
            info["episode_metrics"] = self.batch.episode_metrics(0)
            self._needs_reset = True
        if self.render_mode == "human":
            self.render()
        return obs[0].copy(), row[_REWARD], terminated, truncated, info

    def _trace_row(self) -> np.ndarray:
        b = self.batch
        return np.concatenate([[b.k[0] * self.cfg.sim.dt], b.last_perceived_ac[0],
                               b.last_perceived_sim[0]])

    def render(self) -> np.ndarray | None:
        """The hexapod (legs coloured by stroke margin) and the episode's perceived-cue traces:
        an RGB array for ``rgb_array``, a window for ``human`` (returns None); a warning and
        None without a render mode."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode= to the "
                            "constructor (allowed: 'rgb_array', 'human')")
            return None
        from washout_gym.envs.render import HexapodRenderer

        if self._renderer is None:
            self._renderer = HexapodRenderer(self.cfg, human=self.render_mode == "human")
        frame = self._renderer.draw(self.batch, 0, self._history)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """Close the renderer (its window in human mode), if one was opened."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
