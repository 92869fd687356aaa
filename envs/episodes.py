"""Batched episodes: the one piece of code that both the single and the vector environment
(and the SB3 adapter) run. It translates between RL and the physics core; it holds no physics.

For ``B`` members it keeps: the physics core, which scenario each member flies and how far it
is, the last action, and the interval/episode fidelity sums. :meth:`EpisodeBatch.step` maps
actions to washout parameters, runs ``substeps`` sim steps, and returns observation, reward
terms, termination and truncation for every member at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.errors import ActionError, ScenarioError
from washout_gym.envs.physics.core import MotionCueingCore
from washout_gym.envs.physics.metrics import CHANNELS, FidelityAccumulator
from washout_gym.envs.physics.motion_base import SPMSEmulationBase
from washout_gym.envs.reward import reward_terms

Array = NDArray[np.float64]

OBS_BOUND = 10.0
"""Observations are clipped to [-OBS_BOUND, OBS_BOUND] (finite Box bounds)."""


class ScenarioBank:
    """Scenarios resampled to the sim step and concatenated, so that B members read their
    current samples with one fancy index (no loop over members).

    f, w: ``(M, 3)`` specific force [m/s², aircraft body axes, pilot station, gravity
    included] and body rate [rad/s]; offsets / lengths per scenario [sim steps].
    """

    def __init__(self, config_path: str, dt: float) -> None:
        self.config_path = config_path
        self.dt = dt
        self.names: list[str] = []
        self.index: dict[str, int] = {}
        self._f: list[Array] = []
        self._w: list[Array] = []
        self.offsets = np.zeros(0, dtype=np.intp)
        self.lengths = np.zeros(0, dtype=np.intp)
        self.f = np.zeros((0, 3))
        self.w = np.zeros((0, 3))

    @staticmethod
    def library(config_path: str):  # noqa: ANN205 - ScenarioLibrary, imported lazily
        from washout_gym.envs.scenarios import ScenarioLibrary

        return ScenarioLibrary.from_config(config_path)

    def ensure(self, names: Sequence[str]) -> None:
        missing = [n for n in names if n not in self.index]
        if not missing:
            return
        lib = self.library(self.config_path)
        for n in missing:
            sc = lib.get(n).resample(self.dt)
            self.index[n] = len(self.names)
            self.names.append(n)
            self._f.append(np.asarray(sc.specific_force, dtype=np.float64))
            self._w.append(np.asarray(sc.angular_rate, dtype=np.float64))
        lengths = np.array([len(f) for f in self._f], dtype=np.intp)
        self.lengths = lengths
        self.offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.intp)
        self.f = np.concatenate(self._f)
        self.w = np.concatenate(self._w)


def scenario_pool(cfg: EnvConfig) -> list[str]:
    """The scenario names an environment draws episodes from (explicit names, or a split)."""
    if cfg.scenario_names:
        return list(cfg.scenario_names)
    lib = ScenarioBank.library(cfg.scenario_config)
    names = list(lib.names(cfg.split))
    if not names:
        raise ScenarioError(f"split {cfg.split!r} of {cfg.scenario_config!r} has no scenarios")
    return names


@dataclass(frozen=True)
class StepOutput:
    """Batched result of :meth:`EpisodeBatch.step` (arrays of length B)."""

    obs: NDArray[np.float32]
    reward: Array
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    info: dict[str, np.ndarray]


class EpisodeBatch:
    """B episodes advanced together on one :class:`MotionCueingCore`."""

    def __init__(self, cfg: EnvConfig, batch: int) -> None:
        self.cfg = cfg
        self.batch = batch
        self.substeps = cfg.substeps
        self.core = MotionCueingCore(batch, cfg.sim, cfg.reference)
        self.pool = scenario_pool(cfg)
        self.bank = ScenarioBank(cfg.scenario_config, cfg.sim.dt)
        self.bank.ensure(self.pool)
        self.n_act = len(cfg.action)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.n_act,), dtype=np.float32)
        base = self.core.base
        self._pos_scale = 1.0 / base.p_l
        self._vel_scale = 1.0 / base.v_l
        if isinstance(base, SPMSEmulationBase):
            g = cfg.sim.spms.geometry
            self._margin_scale = np.full(6, 2.0 / (g.leg_max - g.leg_min))
        else:
            self._margin_scale = 1.0 / base.p_l
        self._f_scale = 1.0 / (0.5 * cfg.sim.g)
        self._w_scale = 1.0 / 0.35
        self._perc_scale = 1.0 / (10.0 * self.core.thresholds)
        self.obs_dim = 6 + 6 + 6 + 6 + 6 + 6 + self.n_act + 6 + 1
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(self.obs_dim,),
                                            dtype=np.float32)
        # per-member episode state
        self.scenario = np.zeros(batch, dtype=np.intp)
        self.k = np.zeros(batch, dtype=np.intp)          # sim steps flown
        self.t_agent = np.zeros(batch, dtype=np.intp)    # agent steps taken
        self.horizon = np.ones(batch, dtype=np.intp)     # agent steps in the episode
        self.action = np.zeros((batch, self.n_act))
        self.last_error = np.zeros((batch, 6))
        self.last_perceived_ac = np.zeros((batch, 6))
        self.last_perceived_sim = np.zeros((batch, 6))
        self.last_limits = np.zeros((batch, 6))
        self.last_margins = np.zeros((batch, 6))   # leg (FSAA: axis) margins [m], last pose
        self.interval = FidelityAccumulator(batch, self.core.thresholds)
        self.episode = FidelityAccumulator(batch, self.core.thresholds)
        self.episode_return = np.zeros(batch)
        self._started = np.zeros(batch, dtype=bool)

    # ------------------------------------------------------------------------------------
    def reset_members(self, idx: NDArray[np.intp], names: Sequence[str]) -> None:
        """Start new episodes for members ``idx`` on scenarios ``names``."""
        unknown = [n for n in names if n not in self.bank.index]
        if unknown:
            self.bank.ensure(unknown)  # raises ScenarioError for a name no library has
        idx = np.asarray(idx, dtype=np.intp)
        sc = np.array([self.bank.index[n] for n in names], dtype=np.intp)
        self.scenario[idx] = sc
        self.k[idx] = 0
        self.t_agent[idx] = 0
        steps = self.bank.lengths[sc] // self.substeps
        if self.cfg.max_episode_steps:
            steps = np.minimum(steps, self.cfg.max_episode_steps)
        if (steps < 1).any():
            bad = [names[int(i)] for i in np.flatnonzero(steps < 1)]
            raise ScenarioError(f"scenario(s) {bad} are shorter than one decision interval "
                                f"({self.cfg.decision_interval:g} s)")
        self.horizon[idx] = 1 if self.cfg.static else steps
        self.action[idx] = 0.0
        self.last_error[idx] = 0.0
        self.last_perceived_ac[idx] = 0.0
        self.last_perceived_sim[idx] = 0.0
        self.core.reset(idx)
        params = self.core.params
        params[idx] = self.cfg.reference_vector()
        self.core.set_params(params)
        self.interval.reset(idx)
        self.episode.reset(idx)
        self.episode_return[idx] = 0.0
        self._started[idx] = True
        neg, pos = self.core.base.position_limits(self.core.base.pose)
        self.last_limits[idx] = np.concatenate([neg[:, :3], pos[:, :3]], axis=1)[idx]
        self.last_margins[idx] = self.core.base.check(self.core.base.pose)[0][idx]

    def sim_steps_of_episode(self) -> NDArray[np.intp]:
        lengths = self.bank.lengths[self.scenario] // self.substeps * self.substeps
        if self.cfg.max_episode_steps:
            lengths = np.minimum(lengths, self.cfg.max_episode_steps * self.substeps)
        return lengths

    # ------------------------------------------------------------------------------------
    def validate_actions(self, actions: object) -> tuple[Array, NDArray[np.intp]]:
        """Check a ``(B, d)`` batch of actions; clip to [-1, 1]. Returns (actions, clipped
        count per member). Raises :class:`ActionError` on NaN/inf/shape/dtype."""
        if isinstance(actions, (str, bytes)) or actions is None:
            raise ActionError(f"action must be an array of {self.n_act} floats in [-1, 1], "
                              f"got {type(actions).__name__} {actions!r}")
        a = np.asarray(actions)
        if a.dtype.kind not in "fiu":
            raise ActionError(f"action must be real numbers (float32 preferred), got dtype "
                              f"{a.dtype}; expected shape {(self.n_act,)} in [-1, 1]")
        expected = (self.batch, self.n_act)
        if a.shape != expected:
            shown = expected[1:] if self.batch == 1 else expected
            raise ActionError(f"action has shape {a.shape[1:] if self.batch == 1 else a.shape}, "
                              f"expected {shown} (one entry per exposed washout parameter: "
                              f"{[p.name for p in self.cfg.action]})")
        a = a.astype(np.float64)
        if not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a))
            names = sorted({self.cfg.action[j].name for j in bad[:, 1]})
            raise ActionError(f"action contains non-finite values (NaN or inf) for {names}; "
                              f"every entry must be a finite number in [-1, 1]")
        clipped = ((a < -1.0) | (a > 1.0)).sum(axis=1)
        return np.clip(a, -1.0, 1.0), clipped

    def step(self, actions: Array, clipped: NDArray[np.intp]) -> StepOutput:
        """Advance every member one agent step with validated ``actions`` ``(B, d)``."""
        if not self._started.all():
            raise RuntimeError("step() before reset(): call reset() first")
        prev = self.action
        self.action = actions
        self.core.set_params(self.cfg.action_to_params(actions))
        core = self.core
        self.interval.reset()
        if self.cfg.static:
            n_steps = self.sim_steps_of_episode()
            n_max = int(n_steps.max())
        else:
            n_steps = None
            n_max = self.substeps
        base_off = self.bank.offsets[self.scenario] + self.k
        bf, bw = self.bank.f, self.bank.w
        active = None
        s = None
        for j in range(n_max):
            if n_steps is not None:
                active = j < n_steps
                row = base_off + np.minimum(j, n_steps - 1)
            else:
                row = base_off + j
            s = core.step(bf[row], bw[row])
            b = s.base
            self.interval.update(s.perceived_ac, s.perceived_sim, b.envelope_hit, b.guard,
                                 b.violation, b.margins.min(axis=1), active)
        assert s is not None
        self.k += n_max if n_steps is None else n_steps
        self.t_agent += 1
        self.episode.merge(self.interval)
        m = self.interval.summary()
        terms = reward_terms(self.cfg.reward, self.interval.mean_squared_error(), m, prev,
                             actions)
        reward = sum(terms.values())
        self.episode_return += reward
        self.last_error = m.error_rms
        self.last_perceived_ac = s.perceived_ac
        self.last_perceived_sim = s.perceived_sim
        b = s.base
        self.last_limits = np.concatenate([b.limits_neg[:, :3], b.limits_pos[:, :3]], axis=1)
        self.last_margins = b.margins
        terminated = np.zeros(self.batch, dtype=bool)
        if "stroke_violation" in self.cfg.terminate_on:
            terminated |= m.stroke_violations > 0
        if "guard_activation" in self.cfg.terminate_on:
            terminated |= m.guard_activations > 0
        if self.cfg.static:
            # one decision per scenario is a one-step (bandit) episode: its end is terminal,
            # there is nothing to bootstrap from
            terminated |= True
        truncated = (self.t_agent >= self.horizon) & ~terminated
        info: dict[str, np.ndarray] = {f"reward_{k}": v for k, v in terms.items()}
        info.update({
            "perceived_error_rms": m.perceived_error_rms,
            "envelope_hits": m.envelope_hits,
            "guard_activations": m.guard_activations,
            "stroke_violations": m.stroke_violations,
            "false_cues": m.false_cues.sum(axis=1),
            "min_margin_m": m.min_margin,
            "clipped_actions": clipped.astype(np.int64),
            "time_s": self.k * self.cfg.sim.dt,
        })
        for c, ch in enumerate(CHANNELS):
            info[f"error_rms_{ch}"] = m.error_rms[:, c]
        return StepOutput(self.observe(), reward, terminated, truncated, info)

    # ------------------------------------------------------------------------------------
    def observe(self) -> NDArray[np.float32]:
        """A fresh ``(B, D)`` float32 observation (see the env docstring for the table)."""
        core = self.core
        base = core.base
        row = self.bank.offsets[self.scenario] + np.minimum(
            self.k, self.bank.lengths[self.scenario] - 1)
        f_ac = self.bank.f[row]
        w_ac = self.bank.w[row]
        one_g = np.array([0.0, 0.0, self.cfg.sim.g])
        lim = self.last_limits
        p_l3 = base.p_l[:3]
        progress = (self.t_agent / np.maximum(self.horizon, 1))[:, None]
        # the exposed parameters as actions: exactly the (clipped) action in force, which is
        # 0 (the reference set) after a reset
        params = self.action
        parts = [
            (f_ac + one_g) * self._f_scale,
            w_ac * self._w_scale,
            self.last_perceived_ac * self._perc_scale,
            base.pose * self._pos_scale,
            base.velocity * self._vel_scale,
            self.last_margins * self._margin_scale,
            lim / np.concatenate([p_l3, p_l3]),
            params,
            self.last_error / 5.0,
            progress,
        ]
        obs = np.concatenate(parts, axis=1)
        np.clip(obs, -OBS_BOUND, OBS_BOUND, out=obs)
        return obs.astype(np.float32)

    def episode_metrics(self, i: int) -> dict[str, float]:
        row = self.episode.summary().row(i)
        row["episode_return"] = float(self.episode_return[i])
        return row
