"""Batched episodes: the one piece of code that both the single and the vector environment
(and the SB3 adapter) run. It translates between RL and the physics core; it holds no physics.

For ``B`` members it keeps: the physics core, which scenario each member flies and how far it
is, the action in force, the interval and episode fidelity sums, and the signals the
observation shows (:mod:`washout_gym.envs.observation`). :meth:`EpisodeBatch.step` takes a
validated batch of actions (:meth:`washout_gym.envs.action.ActionMap.validate`) and makes *one*
compiled call, :func:`agent_step_members`, which for every member: takes the new parameters
if its action changed (the washout's discretisation), runs the ``substeps`` sim steps with their
fidelity sums (:func:`~washout_gym.envs.physics.kernels.step_1` each), adds the interval to the
episode, computes the reward terms (:func:`~washout_gym.envs.reward.reward_terms_1`),
termination and truncation, the info values and the observation. Large batches run on several
threads (``sim.threads``), with the same results.

Per-sim-step observers (:meth:`EpisodeBatch.add_observer`): code that needs every sim step of
an episode (the evaluation's OMCT analysis and traces, the soak checker) registers a callable;
the step then also records the interval's sim steps and passes them as a :class:`SimSteps`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.action import (
    ACTION_MAP,
    MAX_ACTIONS,
    ActionMap,
    BankActions,
    MotionActions,
    Validated,
    _real_array,
    action_space,
    params_of,
)
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.cue_features import (
    CUE_FEATURES,
    FEATURE_MODEL,
    N_FEATURES,
    feature_model,
    feature_rows,
    features_out_1,
    features_reset_1,
    features_step_1,
    tabulate_into,
)
from washout_gym.envs.observation import (
    MAX_SIGNALS,
    OBS_MAP,
    ObservationMap,
    Scales,
    observe_1,
    select_blocks,
)
from washout_gym.envs.observation import signal_slices as _signal_slices
from washout_gym.envs.physics.core import MotionCueingCore, core_step_of
from washout_gym.envs.physics.jit import (
    A1,
    A2,
    A3,
    F4_2,
    I1,
    I8,
    M1,
    R2,
    Record,
    kernel,
    records,
    struct,
)
from washout_gym.envs.physics.kernels import (
    CORE,
    CORE_MODEL,
    STEP,
    TRACE,
    TRACE_SIZE,
    reset_1,
    step_1,
    trace_1,
)
from washout_gym.envs.physics.metrics import (
    CHANNELS,
    SUMS,
    clear_1,
    merge_1,
    new_sums,
    summarise,
)
from washout_gym.envs.physics.motion_base import limits_1, margin_1
from washout_gym.envs.physics.motion_command import motion_model_of
from washout_gym.envs.physics.washout import set_params_1
from washout_gym.envs.reward import REWARD, REWARD_TERMS, reward_record, reward_terms_1
from washout_gym.envs.scenarios.bank import ScenarioBank
from washout_gym.envs.shadow import shadow_errors
from washout_gym.envs.util.errors import ScenarioError

Array = NDArray[np.float64]

__all__ = ["EpisodeBatch", "SimSteps", "StepOutput", "INFO_COLUMNS", "INFO_ITEMS",
           "EPISODE", "EPISODE_MODEL", "scenario_pool", "agent_step_members"]

INFO_COLUMNS: tuple[str, ...] = (
    *(f"reward_{t}" for t in REWARD_TERMS), "reward", "perceived_error_rms", "envelope_hits",
    "guard_activations", "stroke_violations", "false_cues", "min_margin_m", "time_s",
    *(f"error_rms_{c}" for c in CHANNELS), "terminated", "truncated")
"""Columns of the compiled step's per-member info row (SI; counts as floats)."""

_I = {k: i for i, k in enumerate(INFO_COLUMNS)}
_I_TERMS, _I_REWARD, _I_PERR, _I_ENV, _I_GUARD, _I_VIOL, _I_FALSE, _I_MARGIN, _I_TIME = (
    _I[k] for k in ("reward_perceived_error", "reward", "perceived_error_rms", "envelope_hits",
                    "guard_activations", "stroke_violations", "false_cues", "min_margin_m",
                    "time_s"))
_I_ERR, _I_TERM, _I_TRUNC = _I["error_rms_fx"], _I["terminated"], _I["truncated"]
_N_INFO = len(INFO_COLUMNS)
INFO_ITEMS: tuple[tuple[str, int], ...] = tuple(
    (k, i) for i, k in enumerate(INFO_COLUMNS) if k not in ("reward", "terminated", "truncated"))
"""``(key, column)`` of the ``info`` entries (the info row without reward and end flags)."""

_SIG = _signal_slices(0)
_S_AF, _S_AW, _S_PAC, _S_PSIM, _S_POSE, _S_VEL, _S_MARG, _S_LIM, _S_ERR, _S_FEAT, _S_ACT = (
    _SIG[k].start for k in ("aircraft_f", "aircraft_omega", "perceived_ac", "perceived_sim",
                            "pose", "velocity", "margins", "limits", "error_rms",
                            "cue_features", "action"))
_C_PAC, _C_PSIM, _C_MARG, _C_NEG, _C_POS = (STEP[k].start for k in (
    "perceived_ac", "perceived_sim", "margins", "limits_neg", "limits_pos"))

EPISODE_MODEL = struct([("substeps", np.int64), ("static", np.bool_), ("max_steps", np.int64),
                        ("dt", np.float64), ("g", np.float64),
                        ("terminate_violation", np.bool_), ("terminate_guard", np.bool_),
                        ("reward", REWARD), ("action", ACTION_MAP), ("obs", OBS_MAP),
                        ("features", FEATURE_MODEL), ("features_on", np.bool_)])
"""The episodes' constants (record type). substeps: sim steps per agent step. static: one
action per episode (the whole scenario in one step). max_steps: horizon cap in agent steps (0:
the scenario's end). dt [s], g [m/s²]. terminate_violation, terminate_guard: the events that
end an episode. reward, action, obs: the reward weights, the action map and the observation
(:data:`~washout_gym.envs.reward.REWARD`, :data:`~washout_gym.envs.action.ACTION_MAP`,
:data:`~washout_gym.envs.observation.OBS_MAP`). features: the cue features' constants
(:data:`~washout_gym.envs.cue_features.FEATURE_MODEL`); features_on: whether they are
computed (only when the observation shows them)."""

EPISODE = struct([("start", np.int64), ("length", np.int64), ("k", np.int64),
                  ("t_agent", np.int64), ("horizon", np.int64),
                  ("action", np.float64, (MAX_ACTIONS,)),
                  ("signals", np.float64, (MAX_SIGNALS,)), ("interval", SUMS),
                  ("episode", SUMS), ("episode_return", np.float64),
                  ("params", np.float64, (MAX_ACTIONS,)),
                  ("scratch", np.float64, (MAX_ACTIONS,)), ("features", CUE_FEATURES),
                  ("feature_row", np.int64), ("scenario", np.int64),
                  ("shadow", np.float64), ("shadow_mean", np.float64)])
"""One member's episode (record type), advanced in place by :func:`agent_step_members`. start,
length: the bank row of the scenario's first sample and its length [sim steps]. k: sim steps
flown. t_agent: agent steps taken. horizon: agent steps in the episode. action: the action in
force (first d entries). signals: :data:`~washout_gym.envs.observation.SIGNALS`. interval,
episode: fidelity sums. episode_return. params, scratch: work space. features: the cue
features' state (:data:`~washout_gym.envs.cue_features.CUE_FEATURES`), live only at the
episode's start and past its scenario's end: in between the features are read from the
scenario's table (:func:`~washout_gym.envs.cue_features.tabulate_into`), from row
feature_row on; scenario: the scenario's index in the bank (and its table). shadow: the interval's
sum of the shadow drive's weighted squared perceived error, shadow_mean its mean over the
whole episode (the shadow rewards, :mod:`washout_gym.envs.reward`)."""

_CORE_MODELS, _CORES = records(CORE_MODEL), records(CORE)
_MODELS, _EPISODES = records(EPISODE_MODEL), records(EPISODE)
_FEATURE_ENDS = records(CUE_FEATURES)


@kernel()
def sim_steps_1(em: Record, e: Record) -> int:  # pragma: no cover - compiled
    """Sim steps of a member's next agent step: ``substeps``, or (static) its episode."""
    if not em.static:
        return em.substeps
    n = e.length // em.substeps * em.substeps
    if em.max_steps > 0:
        n = min(n, em.max_steps * em.substeps)
    return n


@kernel()
def features_signal_1(em: Record, e: Record, ftable: Array,
                      sig: Array) -> None:  # pragma: no cover - compiled
    """A member's cue features into its signals: at the episode's start (k = 0) and past its
    scenario's end from its live state, else its scenario's tabulated features after its k
    sim steps (k is a whole number of agent steps: every interval is, :func:`sim_steps_1`)."""
    k = e.k
    if k == 0 or k > e.length:
        features_out_1(em.features, e.features, sig, _S_FEAT)
    else:
        row = e.feature_row + k // em.substeps - 1
        for i in range(N_FEATURES):
            sig[_S_FEAT + i] = ftable[row, i]


@kernel()
def features_past_end_1(em: Record, e: Record, bank: Array, fends: np.ndarray, k0: int,
                        n: int) -> None:  # pragma: no cover - compiled
    """The live feature state of a member whose interval of ``n`` sim steps from ``k0`` went
    past its scenario's end (each such step holds the last sample, as the chain does): from
    the scenario's state at its end (``fends``) if the interval started within it."""
    extra = n
    if k0 <= e.length:
        src, dst = fends[e.scenario], e.features
        for i in range(src.lp.shape[0]):
            for c in range(6):
                dst.lp[i, c] = src.lp[i, c]
                dst.energy[i, c] = src.energy[i, c]
        extra = k0 + n - e.length
    last = e.start + e.length - 1
    for _ in range(extra):
        features_step_1(em.features, e.features, bank, last, em.g)


@kernel()
def signals_1(em: Record, r: Record, e: Record, bank: Array,
              ftable: Array) -> None:  # pragma: no cover
    """A member's signals (:data:`~washout_gym.envs.observation.SIGNALS`) from its state after
    an agent step (or a reset): its :data:`~washout_gym.envs.physics.kernels.CORE` record
    ``r`` and :data:`EPISODE` record ``e`` (``ftable``: the cue features' table)."""
    sig, st, base = e.signals, r.step, r.base
    row = e.start + min(e.k, e.length - 1)
    sig[_S_AF] = bank[row, 0] + 0.0
    sig[_S_AF + 1] = bank[row, 1] + 0.0
    sig[_S_AF + 2] = bank[row, 2] + em.g
    n = max(e.interval.counts[0], 1.0)
    for i in range(3):
        sig[_S_AW + i] = bank[row, 3 + i]
        sig[_S_LIM + i] = st[_C_NEG + i]
        sig[_S_LIM + 3 + i] = st[_C_POS + i]
    for i in range(6):
        sig[_S_PAC + i] = st[_C_PAC + i]
        sig[_S_PSIM + i] = st[_C_PSIM + i]
        sig[_S_POSE + i] = base.pose[i]
        sig[_S_VEL + i] = base.velocity[i]
        sig[_S_MARG + i] = st[_C_MARG + i]
        sig[_S_ERR + i] = np.sqrt(e.interval.sums[0, i] / n)
    if em.features_on:
        features_signal_1(em, e, ftable, sig)
    for j in range(em.action.size):
        sig[_S_ACT + j] = e.action[j]


@kernel()
def _info_1(em: Record, e: Record, reward: float,
            info: Array) -> None:  # pragma: no cover - compiled
    """The info values, termination and truncation of a member's interval into ``info``."""
    acc = e.interval
    n = max(acc.counts[0], 1.0)
    ms_total = 0.0
    false_cues = 0.0
    for c in range(6):
        ms = acc.sums[0, c] / n
        ms_total += ms
        false_cues += acc.sums[7, c]
        info[_I_ERR + c] = np.sqrt(ms)
    info[_I_REWARD] = reward
    info[_I_PERR] = np.sqrt(ms_total / 6)
    info[_I_ENV] = acc.counts[1]
    info[_I_GUARD] = acc.counts[2]
    info[_I_VIOL] = acc.counts[3]
    info[_I_FALSE] = false_cues
    info[_I_MARGIN] = acc.min_margin
    info[_I_TIME] = e.k * em.dt
    term = em.static or (em.terminate_violation and acc.counts[3] > 0.0) \
        or (em.terminate_guard and acc.counts[2] > 0.0)
    info[_I_TERM] = 1.0 if term else 0.0
    info[_I_TRUNC] = 1.0 if (e.t_agent >= e.horizon and not term) else 0.0


@kernel()
def interval_1(cm: Record, r: Record, e: Record, bank: Array, shadow: Array, n: int,
               trace: Array, b: int) -> None:  # pragma: no cover - compiled
    """The ``n`` sim steps of a member's agent step from its sim step ``e.k`` on (the whole
    chain, :func:`~washout_gym.envs.physics.kernels.step_1`, into its interval's sums; a
    member stepped past its scenario's end holds the last sample) and their shadow-drive sum;
    with a non-empty ``trace``, sim step ``j`` also into ``trace[b, j]``. ``e.k`` is left as
    it was."""
    last = e.start + e.length - 1
    tracing = trace.shape[0] > 0
    k0 = e.k
    for j in range(n):
        k = min(e.start + k0 + j, last)
        step_1(cm, r, bank[k, 0], bank[k, 1], bank[k, 2], bank[k, 3], bank[k, 4], bank[k, 5],
               e.interval)
        e.shadow += shadow[k]
        if tracing:
            trace_1(r, trace, b, j)


@kernel()
def _agent_step_1(cm: Record, r: Record, em: Record, e: Record, bank: Array, shadow: Array,
                  ftable: Array, fends: np.ndarray, action: Array, changed: bool, lin: Array,
                  pre: Array,
                  obs: NDArray[np.float32], info: Array, trace: Array,
                  b: int) -> None:  # pragma: no cover - compiled
    """One agent step of one member (records ``r``, ``e``; :func:`agent_step_members`)."""
    if changed:
        params_of(em.action, lin, pre, e.params)
        set_params_1(r.washout, cm.dt, e.params[:em.action.n_params])
    clear_1(e.interval)
    e.shadow = 0.0
    n = sim_steps_1(em, e)
    k0 = e.k
    interval_1(cm, r, e, bank, shadow, n, trace, b)
    e.k = k0 + n
    if em.features_on and e.k > e.length:     # else the table has them (signals_1)
        features_past_end_1(em, e, bank, fends, k0, n)
    e.t_agent += 1
    merge_1(e.episode, e.interval)
    d = em.action.size
    rw = reward_terms_1(em.reward, e.interval, action, e.action, d, e.scratch, info, _I_TERMS,
                        e.shadow, e.shadow_mean, e.horizon)
    for j in range(d):
        e.action[j] = action[j]
    e.episode_return += rw
    _info_1(em, e, rw, info)
    signals_1(em, r, e, bank, ftable)
    observe_1(e.signals, em.obs, obs)


_STEP = (_CORE_MODELS, _CORES, _MODELS, _EPISODES, R2, A1, R2, _FEATURE_ENDS, A2, M1, A2, A2,
         F4_2, A2, A3)


@kernel(_STEP)
def agent_step_members(cm: np.ndarray, cs: np.ndarray, em: np.ndarray, es: np.ndarray,
                       bank: Array, shadow: Array, ftable: Array, fends: np.ndarray,
                       action: Array,
                       changed: NDArray[np.bool_], lin: Array,
                       pre: Array, obs: NDArray[np.float32], info: Array,
                       trace: Array) -> None:  # pragma: no cover - compiled
    """One agent step of every member (module docstring): validated ``action`` ``(B, d)``,
    the members whose action ``changed`` and their mapped values ``lin``, ``pre``
    (:meth:`~washout_gym.envs.action.ActionMap.validate`); ``ftable``, ``fends``: the cue
    features' table and end states (:func:`~washout_gym.envs.cue_features.tabulate_into`;
    empty when the observation does not show them); writes ``obs`` ``(B, D)`` and
    ``info`` ``(B, len(INFO_COLUMNS))``; a non-empty ``trace`` ``(B, n, TRACE_SIZE)`` receives
    the sim steps."""
    for b in range(cs.shape[0]):
        _agent_step_1(cm[0], cs[b], em[0], es[b], bank, shadow, ftable, fends, action[b],
                      changed[b], lin[b], pre[b], obs[b], info[b], trace, b)


@kernel((*_STEP, I8), parallel=True)
def agent_step_members_parallel(cm: np.ndarray, cs: np.ndarray, em: np.ndarray,
                                es: np.ndarray, bank: Array, shadow: Array,
                                ftable: Array, fends: np.ndarray, action: Array,
                                changed: NDArray[np.bool_], lin: Array, pre: Array,
                                obs: NDArray[np.float32], info: Array, trace: Array,
                                n_threads: int) -> None:  # pragma: no cover - compiled
    """:func:`agent_step_members` with the members spread over numba's threads (as many
    as :class:`~washout_gym.envs.physics.jit.MemberRunner` sets; ``n_threads`` is for the
    record)."""
    for b in numba.prange(cs.shape[0]):
        _agent_step_1(cm[0], cs[b], em[0], es[b], bank, shadow, ftable, fends, action[b],
                      changed[b], lin[b], pre[b], obs[b], info[b], trace, b)


@kernel((_CORE_MODELS, _CORES, _MODELS, _EPISODES, R2, R2, I1, I1, I1, I1, I1, I1))
def _reset_members(cm: np.ndarray, cs: np.ndarray, em: np.ndarray, es: np.ndarray,
                   bank: Array, ftable: Array, members: NDArray[np.int64],
                   start: NDArray[np.int64], length: NDArray[np.int64],
                   horizon: NDArray[np.int64], scenario: NDArray[np.int64],
                   feature_row: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    """New episodes for ``members``: the chain at neutral and at rest
    (:func:`~washout_gym.envs.physics.kernels.reset_1`) with the reference parameters, the
    scenario rows ``start``, ``length``, the ``horizon``, the ``scenario`` (bank index) and its
    first row of the cue features' table, zero sums, and the signals of the first observation
    (with the limits a first step would use and the margins at neutral)."""
    m, E = cm[0], em[0]
    ref = E.action.reference[:E.action.n_params]
    for i in range(members.shape[0]):
        r, e = cs[members[i]], es[members[i]]
        reset_1(m, r)
        w = r.washout.params
        for j in range(ref.shape[0]):
            if not w[j] == ref[j]:        # NaN before the first episode
                set_params_1(r.washout, m.dt, ref)
                break
        limits_1(m.base, r.base, r.step, _C_NEG, _C_POS)
        margin_1(m.base, r.base, r.step, _C_MARG)
        e.start, e.length, e.horizon = start[i], length[i], horizon[i]
        e.scenario, e.feature_row = scenario[i], feature_row[i]
        e.k, e.t_agent, e.episode_return = 0, 0, 0.0
        e.shadow = 0.0
        e.action[:] = 0.0
        if E.features_on:
            features_reset_1(e.features, bank, start[i], E.g)
        clear_1(e.interval)
        clear_1(e.episode)
        signals_1(E, r, e, bank, ftable)


def scenario_pool(cfg: EnvConfig) -> list[str]:
    """The scenario names an environment draws episodes from (explicit names, or a split)."""
    if cfg.scenario_names:
        return list(cfg.scenario_names)
    from washout_gym.envs.scenarios import ScenarioLibrary

    names = list(ScenarioLibrary.from_config(cfg.scenario_config).names(cfg.split))
    if not names:
        raise ScenarioError(f"split {cfg.split!r} of {cfg.scenario_config!r} has no scenarios")
    return names


@dataclass(frozen=True)
class StepOutput:
    """Batched result of :meth:`EpisodeBatch.step` (arrays of length B).

    ``info`` maps each name to a ``(B,)`` array (views of one fresh array per step): the named
    reward terms ``reward_<term>``, the interval's fidelity metrics and counts,
    ``clipped_actions`` and ``time_s`` [s]. ``info_rows`` is that array, ``(B, R)`` in
    :data:`INFO_COLUMNS` order (``terminated``/``truncated`` as 0/1).
    """

    obs: NDArray[np.float32]
    reward: Array
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    info_rows: Array
    clipped: NDArray[np.int64]

    @property
    def info(self) -> dict[str, np.ndarray]:
        """The ``info`` mapping of the class docstring (built on each access)."""
        out: dict[str, np.ndarray] = {k: self.info_rows[:, i] for k, i in INFO_ITEMS}
        out["clipped_actions"] = self.clipped
        return out


@dataclass(frozen=True)
class SimSteps:
    """The sim steps of one agent step, for :meth:`EpisodeBatch.add_observer`.

    k0: ``(B,)`` the episode's sim-step index of row 0. steps: ``(B,)`` the rows each member
    flew. trace: ``(B, n, TRACE_SIZE)`` (:data:`~washout_gym.envs.physics.kernels.TRACE`
    columns). f_ac, omega_ac: ``(B, n, 3)`` the aircraft cues of each row [m/s², rad/s].
    params: ``(B, P)`` the washout parameters in force. Rows at or beyond ``steps`` are
    meaningless.
    """

    k0: NDArray[np.int64]
    steps: NDArray[np.int64]
    trace: Array
    f_ac: Array
    omega_ac: Array
    params: Array

    def column(self, name: str) -> Array:
        """``(B, n, k)`` one traced quantity (a name of :data:`~.physics.kernels.TRACE`)."""
        return self.trace[:, :, TRACE[name]]

    def core_step(self, j: int):  # noqa: ANN201 - physics.core.CoreStep
        """Row ``j`` as a :class:`~washout_gym.envs.physics.core.CoreStep`."""
        return core_step_of(self.trace[:, j])


class EpisodeBatch:
    """B episodes advanced together on one :class:`MotionCueingCore`."""

    def __init__(self, cfg: EnvConfig, batch: int) -> None:
        self._cfg = cfg
        self.batch = batch
        self.substeps = cfg.substeps
        self.core = MotionCueingCore(batch, cfg.sim, cfg.reference)
        self.pool = scenario_pool(cfg)
        self._families: list[list[str]] | None = None
        if cfg.sampling == "family":
            from washout_gym.envs.scenarios import ScenarioLibrary

            lib = ScenarioLibrary.from_config(cfg.scenario_config)
            groups: dict[str, list[str]] = {}
            for n in self.pool:
                groups.setdefault(lib.entry(n).family, []).append(n)
            self._families = [groups[f] for f in sorted(groups)]
        self.bank = ScenarioBank(cfg.scenario_config, cfg.sim.dt)
        self.bank.ensure(self.pool)
        self.actions = ActionMap(cfg.action, cfg.reference)
        self.n_act = self.actions.size
        self.bank_actions = None if cfg.bank is None else BankActions(cfg.bank, self.actions)
        self.action_space = (self.actions.space if self.bank_actions is None
                             else self.bank_actions.space)
        self.motion_actions: MotionActions | None = None
        """The motion-command part of the action (``motion_command`` mode residual or direct;
        docs/physics.md §8.8), after the parameter part; None without one."""
        self._n_param = cfg.parameter_size
        mc = cfg.motion
        if mc.mode != "none":
            self.motion_actions = MotionActions(mc.names, mc.columns,
                                                mc.scales(tuple(self.core.base.a_l)))
            self.core.model["motion"] = motion_model_of(mc, cfg.sim.dt)
            self.action_space = action_space(cfg.action_size)
            self._zero_params = np.zeros((batch, self.n_act))
        base = self.core.base
        self.scales = Scales(cfg.sim.g, self.core.thresholds, base.p_l, base.v_l,
                             base.margin_scale)
        self.obs_map = ObservationMap(self.n_act, self.scales, select_blocks(cfg.observation))
        self.obs_dim = self.obs_map.size
        self.observation_space = self.obs_map.space
        m = np.zeros(1, dtype=EPISODE_MODEL)
        m["substeps"], m["static"] = self.substeps, bool(cfg.static)
        m["max_steps"], m["dt"], m["g"] = int(cfg.max_episode_steps), cfg.sim.dt, cfg.sim.g
        m["terminate_violation"] = "stroke_violation" in cfg.terminate_on
        m["terminate_guard"] = "guard_activation" in cfg.terminate_on
        m["reward"], m["action"] = reward_record(cfg.reward), self.actions.record
        m["obs"] = self.obs_map.record
        m["features"] = feature_model(cfg.sim.dt, self.core.thresholds)
        # the features are computed only when the observation shows them
        m["features_on"] = "cue_features" in self.obs_map.slices
        self.model = m
        """``(1,)`` the :data:`EPISODE_MODEL` record."""
        self.state = np.zeros(batch, dtype=EPISODE)
        """``(B,)`` the :data:`EPISODE` records."""
        self.state["horizon"] = 1
        for k in ("interval", "episode"):
            self.state[k] = new_sums(batch)
        self.scenario = np.zeros(batch, dtype=np.intp)   # index into bank.names
        self._started = np.zeros(batch, dtype=bool)
        self._observers: list[Callable[[SimSteps], None]] = []
        self._no_trace = np.zeros((0, 0, TRACE_SIZE))
        self._shadow_of: dict[str, Array] = {}    # scenario -> shadow drive's error per step
        self.shadow = np.zeros(self.bank.data.shape[0])
        """``(M,)`` the shadow drive's weighted squared perceived error per bank row (zero
        unless the reward compares with a shadow, :mod:`washout_gym.envs.shadow`)."""
        self._sync_shadow()
        self._clear_features()
        self._sync_features()

    @property
    def cfg(self) -> EnvConfig:
        """The env config. Assigning one changes the horizon cap (``max_episode_steps``) the
        compiled step uses from the next reset on; the rest is fixed at construction."""
        return self._cfg

    @cfg.setter
    def cfg(self, cfg: EnvConfig) -> None:
        self._cfg = cfg
        self.model["max_steps"] = int(cfg.max_episode_steps)

    # -- per-member views -----------------------------------------------------------------

    @property
    def k(self) -> NDArray[np.int64]:
        """``(B,)`` sim steps flown in the current episodes (a view)."""
        return self.state["k"]

    @property
    def t_agent(self) -> NDArray[np.int64]:
        """``(B,)`` agent steps taken in the current episodes (a view)."""
        return self.state["t_agent"]

    @property
    def horizon(self) -> NDArray[np.int64]:
        """``(B,)`` agent steps of the current episodes (a view)."""
        return self.state["horizon"]

    @property
    def action(self) -> Array:
        """``(B, d)`` the (clipped) action in force; 0 (the reference set) after a reset."""
        return self.state["action"][:, :self.n_act]

    @property
    def episode_return(self) -> Array:
        """``(B,)`` the reward summed over the current episodes (a view)."""
        return self.state["episode_return"]

    def signal(self, name: str) -> Array:
        """``(B, n)`` one signal (:data:`~washout_gym.envs.observation.SIGNALS`), a view."""
        return self.state["signals"][:, _signal_slices(self.n_act)[name]]

    @property
    def last_perceived_ac(self) -> Array:
        """``(B, 6)`` the last sim step's perceived aircraft cue."""
        return self.signal("perceived_ac")

    @property
    def last_perceived_sim(self) -> Array:
        """``(B, 6)`` the last sim step's perceived simulator cue."""
        return self.signal("perceived_sim")

    # -- episodes -------------------------------------------------------------------------

    def reset_members(self, idx: NDArray[np.intp], names: Sequence[str]) -> None:
        """Start new episodes for members ``idx`` on scenarios ``names``."""
        unknown = [n for n in names if n not in self.bank.index]
        if unknown:
            self.bank.ensure(unknown)  # raises ScenarioError for a name no library has
        if unknown or self._feature_done.size != len(self.bank.names):
            # (the bank may also have grown by a direct ensure of someone else's)
            self._sync_shadow()
            self._sync_features()
        idx = np.asarray(idx, dtype=np.intp)
        sc = np.array([self.bank.index[n] for n in names], dtype=np.intp)
        lengths = self.bank.lengths[sc]
        steps = lengths // self.substeps
        if self.cfg.max_episode_steps:
            steps = np.minimum(steps, self.cfg.max_episode_steps)
        if (steps < 1).any():
            bad = [names[int(i)] for i in np.flatnonzero(steps < 1)]
            raise ScenarioError(f"scenario(s) {bad} are shorter than one decision interval "
                                f"({self.cfg.decision_interval:g} s)")
        self.scenario[idx] = sc
        self._ensure_features(sc)
        _reset_members(self.core.model, self.core.state, self.model, self.state,
                       self.bank.data, self.feature_table, idx.astype(np.int64),
                       self.bank.offsets[sc], lengths.astype(np.int64),
                       np.ones_like(steps) if self.cfg.static else steps.astype(np.int64),
                       sc.astype(np.int64), self.feature_rows[sc])
        if self._shadow_of:
            n_sim = steps * self.substeps if not self.cfg.static else \
                np.minimum(lengths // self.substeps * self.substeps,
                           steps * self.substeps)
            self.state["shadow_mean"][idx] = [
                float(self._shadow_of[names[i]][:max(int(n_sim[i]), 1)].mean())
                for i in range(len(names))]
        self._started[idx] = True

    def sim_steps_of_episode(self) -> NDArray[np.intp]:
        """``(B,)`` the sim steps each member's current episode lasts."""
        lengths = self.bank.lengths[self.scenario] // self.substeps * self.substeps
        if self.cfg.max_episode_steps:
            lengths = np.minimum(lengths, self.cfg.max_episode_steps * self.substeps)
        return lengths

    def draw_scenario(self, rng: np.random.Generator) -> str:
        """A scenario of the pool for a new episode, drawn with ``rng`` (the env's seeded
        generator): uniformly over the pool, or (``scenarios.sampling: family``) a family
        uniformly, then a scenario of it uniformly, so that every family weighs the same, as
        in the evaluation's headline."""
        if self._families is None:
            return self.pool[int(rng.integers(len(self.pool)))]
        fam = self._families[int(rng.integers(len(self._families)))]
        return fam[int(rng.integers(len(fam)))]

    def validate_actions(self, actions: object, into: Validated | None = None) -> Validated:
        """Check a ``(B, d)`` batch of actions (:meth:`ActionMap.validate`) against the action
        in force; with an action bank, a ``(B, K)`` batch of bank weights first
        (:meth:`BankActions.blend`). Raises :class:`~washout_gym.envs.util.errors.ActionError` on
        NaN/inf/shape/dtype. ``into``: arrays to overwrite (:meth:`ActionMap.buffers`; the
        parameter path only)."""
        if self.motion_actions is not None:
            return self._validate_with_motion(actions)
        return self._validate_parameters(actions, into)

    def _validate_parameters(self, actions: object, into: Validated | None = None
                             ) -> Validated:
        if self.bank_actions is not None:
            blended, clipped = self.bank_actions.blend(actions, self.batch)
            v = self.actions.validate(blended, self.batch, self.state["action"], into=into)
            return v._replace(clipped=clipped)
        return self.actions.validate(actions, self.batch, self.state["action"], into=into)

    @property
    def action_names(self) -> tuple[str, ...]:
        """The names of the action's entries: the parameter part (exposed parameters or bank
        vectors; none if the motion-command mode leaves it out), then the motion part."""
        params = (self.actions.names if self.bank_actions is None else self.bank_actions.names)
        motion = () if self.motion_actions is None else self.motion_actions.names
        return (params if self._n_param else ()) + motion

    def _validate_with_motion(self, actions: object) -> Validated:
        """The parameter part (as without a motion command; a = 0 when the mode leaves it out)
        and the motion part (:meth:`MotionActions.targets`) of a ``(B, n_param + n_motion)``
        batch of actions."""
        assert self.motion_actions is not None
        names = self.action_names
        a = _real_array(actions, self.batch, len(names), f"{len(names)} floats in [-1, 1]",
                        f"shape {(len(names),)} in [-1, 1]",
                        f"the parameter part, then the motion command: {list(names)}",
                        repr_value=True)
        n = self._n_param
        motion, clipped = self.motion_actions.targets(a[:, n:])
        if n:
            v = self._validate_parameters(np.ascontiguousarray(a[:, :n]))
        else:
            v = self.actions.validate(self._zero_params, self.batch, self.state["action"])
        return v._replace(clipped=v.clipped + clipped, motion=motion)

    def _sync_shadow(self) -> None:
        """The shadow drive's errors for every scenario of the bank (computed once per
        scenario; only when the reward uses them), aligned with the bank's rows."""
        rw = self.cfg.reward
        if rw.mode == "error":
            # unused, but the compiled step reads a row of it for every bank row it flies
            if self.shadow.shape[0] != self.bank.data.shape[0]:
                self.shadow = np.zeros(self.bank.data.shape[0])
            return
        todo = [n for n in self.bank.names if n not in self._shadow_of]
        if todo:
            params = (rw.shadow or self.cfg.reference).vector()
            ix = [self.bank.index[n] for n in todo]
            e2 = shadow_errors(self.cfg.sim, params, self.bank.data,
                               self.bank.offsets[ix], self.bank.lengths[ix],
                               rw.channel_weights)
            for n, i in zip(todo, ix):
                o, n_rows = int(self.bank.offsets[i]), int(self.bank.lengths[i])
                self._shadow_of[n] = e2[o:o + n_rows].copy()
        shadow = np.zeros(self.bank.data.shape[0])
        for n, i in self.bank.index.items():
            o = int(self.bank.offsets[i])
            shadow[o:o + int(self.bank.lengths[i])] = self._shadow_of[n]
        self.shadow = shadow

    def _clear_features(self) -> None:
        """No cue-feature table yet (:meth:`_sync_features` lays one out)."""
        self._feature_table: Array = np.zeros((0, N_FEATURES))
        self.feature_ends: np.ndarray = np.zeros(0, dtype=CUE_FEATURES)
        self._feature_done: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def _sync_features(self) -> None:
        """The cue features' table laid out for every scenario of the bank, in bank order
        (:func:`~washout_gym.envs.cue_features.tabulate_into`): ``feature_table`` ``(R,
        N_FEATURES)`` (a read-only view; scenario i from row ``feature_rows[i]`` on) and
        ``feature_ends`` ``(S,)``; a scenario is tabulated when a member first flies it
        (:meth:`_ensure_features`), so its zero rows cost no memory until then. What the table
        held for the scenarios already there is kept. Empty when the observation does not
        show the features."""
        n = len(self.bank.names)
        old = self._feature_done
        if not self.model["features_on"][0]:
            rows, total = np.zeros(n, dtype=np.int64), 0
        else:
            at = feature_rows(self.bank.lengths, self.substeps)
            rows, total = at[:-1], int(at[-1])
        table = np.zeros((total, N_FEATURES))
        ends = np.zeros(n, dtype=CUE_FEATURES)
        done = np.zeros(n, dtype=bool)
        m = old.size                    # the bank keeps its scenarios first, in their order
        if m and total:
            table[:self._feature_table.shape[0]] = self._feature_table
            ends[:m], done[:m] = self.feature_ends, old
        self._feature_table, self.feature_ends, self._feature_done = table, ends, done
        self.feature_rows = rows
        self.feature_table = table.view()
        self.feature_table.setflags(write=False)

    def _ensure_features(self, sc: NDArray[np.intp]) -> None:
        """Tabulate the cue features of the bank's scenarios ``sc`` not tabulated yet."""
        if not self.model["features_on"][0]:
            return
        todo = np.unique(sc[~self._feature_done[sc]])
        if todo.size:
            ends = np.zeros(todo.size, dtype=CUE_FEATURES)
            tabulate_into(self.model["features"], self.bank.data, self.bank.offsets[todo],
                          self.bank.lengths[todo], self.feature_rows[todo], self.substeps,
                          self.cfg.sim.g, self._feature_table, ends)
            self.feature_ends[todo] = ends
            self._feature_done[todo] = True

    def add_observer(self, fn: Callable[[SimSteps], None]) -> None:
        """Call ``fn`` with the :class:`SimSteps` of every later agent step."""
        self._observers.append(fn)

    def remove_observer(self, fn: Callable[[SimSteps], None]) -> None:
        """Stop calling ``fn`` (added by :meth:`add_observer`)."""
        self._observers.remove(fn)

    def step(self, v: Validated, obs: NDArray[np.float32] | None = None,
             info: Array | None = None) -> StepOutput:
        """Advance every member one agent step with validated actions (module docstring);
        ``obs`` ``(B, D)`` float32 and ``info`` ``(B, len(INFO_COLUMNS))``: arrays to write
        (and return) instead of new ones."""
        if not self._started.all():
            raise RuntimeError("step() before reset(): call reset() first")
        B = self.batch
        s = self.state
        if obs is None:
            obs = np.empty((B, self.obs_dim), dtype=np.float32)
        if info is None:
            info = np.empty((B, _N_INFO))
        trace, k0 = self._no_trace, None
        if self._observers:
            n = int(self.sim_steps_of_episode().max()) if self.cfg.static else self.substeps
            trace, k0 = np.zeros((B, n, TRACE_SIZE)), s["k"].copy()
        self._run(v, obs, info, trace)
        if k0 is not None:
            self._notify(k0, trace)
        return StepOutput(obs, info[:, _I_REWARD], info[:, _I_TERM] != 0.0,
                          info[:, _I_TRUNC] != 0.0, info, v.clipped)

    def step_into(self, v: Validated, obs: NDArray[np.float32], info: Array) -> None:
        """:meth:`step` writing only ``obs`` and ``info`` (the single env's path: no
        :class:`StepOutput`; the same one compiled call)."""
        if self._observers or not self._started.all():
            self.step(v, obs, info)
        else:
            self._run(v, obs, info, self._no_trace)

    def _run(self, v: Validated, obs: NDArray[np.float32], info: Array, trace: Array) -> None:
        """The one compiled call of an agent step (:func:`agent_step_members`), on one thread
        or several (:class:`~washout_gym.envs.physics.jit.MemberRunner`)."""
        B, s, cs = self.batch, self.state, self.core
        if v.motion is not None:
            cs.state["motion"]["target"][:] = v.motion
        work = B * self.substeps if B < 32 or not self._cfg.static else \
            B * float(s["length"].mean())
        cs.runner(agent_step_members, agent_step_members_parallel,
                  (cs.model, cs.state, self.model, s, self.bank.data, self.shadow,
                   self.feature_table, self.feature_ends, v.action, v.changed, v.lin, v.pre,
                   obs, info, trace), B, work)

    def _notify(self, k0: NDArray[np.int64], trace: Array) -> None:
        s = self.state
        steps = s["k"] - k0
        n = trace.shape[1]
        rows = s["start"][:, None] + np.minimum(k0[:, None] + np.arange(n),
                                                s["length"][:, None] - 1)
        cues = self.bank.data[rows]
        sim = SimSteps(k0, steps, trace, cues[..., :3], cues[..., 3:], self.core.params)
        for fn in list(self._observers):
            fn(sim)

    def observe(self) -> NDArray[np.float32]:
        """A fresh ``(B, D)`` float32 observation of the current signals (the table of
        :mod:`washout_gym.envs.observation`)."""
        return self.obs_map.observe(self.state["signals"])

    def episode_metrics(self, i: int) -> dict[str, float]:
        """Member ``i``'s metrics of its whole episode so far, with ``episode_return``."""
        return self.episode_metrics_of(np.array([i]))[0]

    def episode_metrics_of(self, idx: NDArray[np.intp]) -> list[dict[str, float]]:
        """:meth:`episode_metrics` of members ``idx`` (one summary for all of them)."""
        metrics = summarise(self.state["episode"][idx])
        returns = self.state["episode_return"][idx].tolist()
        rows = []
        for j, ret in enumerate(returns):
            row = metrics.row(j)
            row["episode_return"] = float(ret)
            rows.append(row)
        return rows

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_observers"] = []
        # the cue features' table is derived from the bank: rebuilt, not pickled
        for k in ("_feature_table", "feature_table", "feature_ends", "feature_rows",
                  "_feature_done"):
            state.pop(k, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._clear_features()
        self._sync_features()
        self._ensure_features(self.scenario[self._started])
