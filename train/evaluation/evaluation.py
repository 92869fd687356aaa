"""Evaluation: every agent on the same scenarios and reset seeds, one result object.

Episodes run through the native vector env (one member per scenario, ``reset(seed=seed,
options={"scenario": names})``), which is :class:`~washout_gym.envs.episodes.EpisodeBatch`
like the single env, so the numbers equal the single env's (tested). Each agent runs in the
evaluation's env config (physics, perception, reward); only what gives its actions their
meaning is taken from the agent (its exposed action set, if it was trained on a different
one, and the reference set a residual learner acts around).

Per episode, a row holds every metric of docs/physics.md §6 (from
:meth:`EpisodeBatch.episode_metrics`) plus ``false_cues`` (all channels) and ``workspace_use``
(1 - minimum leg margin / the neutral pose's margin). The washout parameters in force at every
agent step are recorded; the time histories that the OMCT analysis (:mod:`.omct`) and the plots
need are made by replaying that parameter schedule through the physics core
(:func:`washout_gym.envs.physics.core.simulate`), which reproduces the env's episode exactly
(checked on every replayed episode, and by a test). Nothing patches the physics.

Anchors: every evaluation includes the reference drive (added if not asked for), and the
report treats four kinds of agent as anchors, named so that no bound can be mistaken for a
learned agent: ``reference`` (the reference drive), ``still...`` (the cab held still),
``tuned...`` (a static vector tuned on the training split) and ``oracle...`` (one vector per
scenario, tuned on the evaluated scenarios themselves: an upper bound, not a result). These
name prefixes are reserved for those kinds.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import Agent
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.physics.metrics import CHANNELS, FidelityAccumulator
from washout_gym.envs.util.errors import ConfigError, ScenarioError
from washout_gym.train.common.episode_row import EpisodeRow
from washout_gym.train.common.headline import pooled_name
from washout_gym.train.common.run_config import EnvSpec, check_seeds
from washout_gym.train.evaluation.omct import OMCTInput, omct_input, omct_response
from washout_gym.train.evaluation.splits import select_scenarios
from washout_gym.train.scenarios.scenario_report import describe_time_base

ROLES: dict[str, str] = {"reference": "reference", "still": "still", "tuned": "tuned",
                         "static": "tuned", "oracle": "oracle", "mpc": "mpc",
                         "mpc_preview": "mpc_preview"}
"""Agent kind -> anchor role (the name prefix an anchor of that kind must carry). Other kinds
(trained policies) have the role ``learned``; a static vector not named ``tuned...`` has the
role ``static``."""

ANCHOR_ORDER: tuple[str, ...] = ("still", "reference", "tuned", "oracle")
"""Order of the anchor rows in a report."""


class EvaluationWarning(UserWarning):
    """Something about an evaluation that its report also states (a stale oracle, a replay
    that differs from the env)."""


@dataclass(frozen=True)
class AgentInfo:
    """One evaluated agent: its name (results.csv's ``agent``), kind, role (``reference``,
    ``still``, ``tuned``, ``oracle``, ``static`` or ``learned``), the name it is pooled
    under (``<name>`` for ``<name>_s<seed>``) and the spec it was loaded from."""

    name: str
    kind: str
    role: str
    pooled: str
    spec: str

    @property
    def anchor(self) -> bool:
        """True for the anchor roles of :data:`ANCHOR_ORDER` (still, reference, tuned, oracle)."""
        return self.role in ANCHOR_ORDER


def role_of(name: str, kind: str) -> str:
    """The role of an agent named ``name`` of ``kind``; a :class:`ConfigError` when the name
    does not fit (an anchor kind without its prefix, or a reserved prefix on another kind)."""
    role = ROLES.get(kind, "learned")
    if kind in ("reference", "still", "oracle") and not name.startswith(role):
        raise ConfigError(f"agent {name!r} of kind {kind!r} must be named {role}...: anchor "
                          f"rows carry their kind in their name")
    if kind in ("tuned", "static"):
        return "tuned" if name.startswith("tuned") else "static"
    for prefix in ANCHOR_ORDER:
        if name.startswith(prefix) and role != prefix:
            raise ConfigError(f"agent {name!r} (kind {kind!r}): names starting with "
                              f"{prefix!r} are reserved for the {prefix} anchor; rename it "
                              f"(NAME=KIND:PATH)")
    return role


def agent_env_config(agent: Agent, base: EnvSpec, names: Sequence[str],
                     scenario_config: str | None = None) -> EnvConfig:
    """The env an agent is evaluated in: ``base`` (physics, perception, reward) with the
    scenarios ``names`` (of ``scenario_config`` if given), plus what gives the agent's
    actions their meaning: its own exposed action set (when it differs from ``base``'s, in
    names or ranges), the ``reference`` set its env maps a = 0 to (a residual learner's
    tuned set), the action bank it chooses among, the observation blocks and the decision
    interval it was trained with, and the agent's own
    :meth:`~washout_gym.agents.base.Agent.env_overrides` (the still cab's gain ranges)."""
    scen: dict[str, Any] = {"names": list(names)}
    if scenario_config is not None:
        scen["config"] = scenario_config
    more: dict[str, Any] = {"scenarios": scen}
    base_cfg = base.build()
    if agent.env_spec is not None:
        own = EnvSpec.from_dict(agent.env_spec).build()
        if own.action != base_cfg.action:
            more["action"] = _action_override(own)
        own_overrides = agent.env_spec.get("overrides") or {}
        if own.reference != base_cfg.reference:   # a = 0 of its own config (e.g. tuned.json)
            more["reference"] = own.reference.source
        if own.motion != base_cfg.motion:          # its motion-command mode (§8.8)
            more["motion_command"] = dict(own.raw.get("motion_command") or {})
        for key in ("reference", "action_bank", "observation", "decision_interval"):
            if own_overrides.get(key) is not None:
                more[key] = own_overrides[key]
    more.update(agent.env_overrides(base_cfg))
    return base.build(**more)


def _action_override(cfg: EnvConfig) -> dict[str, Any]:
    return {p.name: {"low": p.low, "high": p.high, "log": p.log} for p in cfg.action}


# ---------------------------------------------------------------------------------------------
# Episodes and their replay
# ---------------------------------------------------------------------------------------------


@dataclass
class Trace:
    """Sim-step time histories of one episode (arrays over time, first axis), from a replay.

    t [s]; f_ac, w_ac: aircraft cues [m/s², rad/s; aircraft body axes, pilot station]; f_sim,
    w_sim: cab cues at the pilot's head [m/s², rad/s; cab body axes]; perceived_ac,
    perceived_sim ``(N, 6)`` (metrics.CHANNELS); legs [m]; pose (S frame); params ``(N, P)``
    the washout parameters in force (PARAM_NAMES order); envelope_hit, guard, violation
    ``(N,)`` event flags."""

    scenario: str
    agent: str
    t: NDArray[np.float64]
    f_ac: NDArray[np.float64]
    w_ac: NDArray[np.float64]
    f_sim: NDArray[np.float64]
    w_sim: NDArray[np.float64]
    perceived_ac: NDArray[np.float64]
    perceived_sim: NDArray[np.float64]
    legs: NDArray[np.float64]
    pose: NDArray[np.float64]
    params: NDArray[np.float64]
    envelope_hit: NDArray[np.bool_]
    guard: NDArray[np.bool_]
    violation: NDArray[np.bool_]

    def thinned(self, max_points: int) -> Trace:
        """This trace with every k-th sample (k the smallest that leaves at most
        ``max_points``), for plotting: what a results folder keeps of a long episode's time
        histories does not grow with its duration."""
        n = self.t.size
        if n <= max_points:
            return self
        k = -(-n // max_points)
        cut = {f.name: getattr(self, f.name)[::k] for f in fields(self)
               if isinstance(getattr(self, f.name), np.ndarray)}
        return replace(self, **cut)


PLOT_POINTS = 20_000
"""Most samples a plotted time history keeps (:meth:`Trace.thinned`): a 2 h recording's
720,000 sim steps become every 36th, the plots' memory and time stay those of a short one."""


@dataclass
class EpisodeRun:
    """One agent's episodes on ``names`` from one reset seed: the result rows (in ``names``
    order) and, per episode, the washout parameters in force at each agent step
    ``(steps, P)``; ``cfg`` is the env they ran in, ``f``/``w`` the aircraft cues each
    member read (sim steps, ``(N_i, 3)``)."""

    agent: str
    cfg: EnvConfig
    names: list[str]
    seed: int
    rows: list[EpisodeRow]
    schedules: list[NDArray[np.float64]]
    f: list[NDArray[np.float64]]
    w: list[NDArray[np.float64]]
    motion: list[NDArray[np.float64]] | None = None
    """Per episode, the motion-command targets in force at each agent step ``(steps, 6)``
    (an env with a ``motion_command`` mode), else None."""


def run_batch(agent: Agent, env_cfg: EnvConfig, names: Sequence[str], seed: int = 0,
              families: dict[str, str] | None = None, progress: bool = False,
              deterministic: bool = True) -> EpisodeRun:
    """Run ``agent`` once on each scenario of ``names`` (one vector-env member each) from
    ``reset(seed=seed, options={"scenario": names})``; ``env_cfg`` must pool ``names``."""
    from washout_gym.envs.util.progress import Progress
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    names = list(names)
    env = WashoutTuningVectorEnv(len(names), env_cfg)
    agent.bind(env_cfg)
    agent.attach(batch := env.batch)
    agent.set_scenarios(names)
    obs, _ = env.reset(seed=seed, options={"scenario": names})
    fam = families or {}
    base = batch.core.base
    neutral_margin = base.check(base.pose)[0].min(axis=1)
    lengths = batch.sim_steps_of_episode().copy()
    offsets = batch.bank.offsets[batch.scenario].copy()
    rows: list[EpisodeRow | None] = [None] * len(names)
    done = np.zeros(len(names), dtype=bool)
    params: list[NDArray[np.float64]] = []
    motion: list[NDArray[np.float64]] = []
    moving = env_cfg.motion.mode != "none"
    bar = Progress(int(batch.horizon.max()), f"eval {agent.name}", "steps", leave=False,
                   enabled=progress)
    state: Any = None
    first = np.ones(len(names), dtype=bool)
    try:
        while not done.all():
            a, state = agent.predict(obs, state, episode_start=first,
                                     deterministic=deterministic)
            first = np.zeros(len(names), dtype=bool)
            obs, _, term, trunc, _ = env.step(a)
            params.append(batch.core.params.copy())  # in force during this agent step
            if moving:
                motion.append(batch.core.state["motion"]["target"].copy())
            ended = (term | trunc) & ~done
            for i in (int(j) for j in np.flatnonzero(ended)):
                m = batch.episode_metrics(i)
                m["false_cues"] = float(sum(m[f"false_cues_{c}"] for c in CHANNELS))
                nm = float(neutral_margin[i])
                m["workspace_use"] = 1.0 - m["min_margin"] / nm if nm > 0 else math.nan
                rows[i] = EpisodeRow(agent.name, agent.kind, names[i], fam.get(names[i], ""),
                                     seed, m, bool(term[i]))
            done |= ended
            bar.update(1)
    finally:
        bar.close()
    sched = np.stack(params)  # (T, B, P)
    steps = [int(r.steps) // env_cfg.substeps if r else 0 for r in rows]
    bank = batch.bank
    return EpisodeRun(agent.name, env_cfg, names, seed, [r for r in rows if r is not None],
                      [sched[:steps[i], i].copy() for i in range(len(names))],
                      [bank.f[offsets[i]:offsets[i] + lengths[i]] for i in range(len(names))],
                      [bank.w[offsets[i]:offsets[i] + lengths[i]] for i in range(len(names))],
                      [np.stack(motion)[:steps[i], i].copy() for i in range(len(names))]
                      if moving else None)


def run_episodes(agent: Agent, env_cfg: EnvConfig, names: Sequence[str], seed: int = 0,
                 families: dict[str, str] | None = None, progress: bool = False,
                 deterministic: bool = True) -> list[EpisodeRow]:
    """The result rows of :func:`run_batch` (one per scenario of ``names``)."""
    return run_batch(agent, env_cfg, names, seed, families, progress, deterministic).rows


def replay(run: EpisodeRun, members: Sequence[int]) -> list[Trace]:
    """Time histories of the episodes ``members`` of ``run``: their parameter schedules (and
    motion-command targets) replayed through a fresh physics core (``simulate(core, f, w,
    reset=True, params=..., params_every=substeps, motion=...)``), episodes of equal length
    in one batch."""
    from washout_gym.envs.physics.core import MotionCueingCore, simulate
    from washout_gym.envs.physics.motion_command import motion_model_of

    cfg = run.cfg
    sub = cfg.substeps
    out: dict[int, Trace] = {}
    by_len: dict[int, list[int]] = {}
    for i in members:
        by_len.setdefault(run.schedules[i].shape[0] * sub, []).append(int(i))
    for n, group in by_len.items():
        if n == 0:
            continue
        f = np.stack([run.f[i][:n] for i in group])
        w = np.stack([run.w[i][:n] for i in group])
        p = np.stack([np.repeat(run.schedules[i], sub, axis=0) for i in group])
        core = MotionCueingCore(len(group), cfg.sim, cfg.reference)
        sched = np.stack([run.schedules[i] for i in group])  # (B, agent steps, P)
        motion = None
        if run.motion is not None:
            core.model["motion"] = motion_model_of(cfg.motion, cfg.sim.dt)
            motion = np.stack([run.motion[i] for i in group])
        res = simulate(core, f, w, reset=True, params=sched, params_every=sub, motion=motion)
        for j, i in enumerate(group):
            out[i] = Trace(run.names[i], run.agent, res.t.copy(), f[j], w[j], res.f_sim[j],
                           res.omega_sim[j], res.perceived_ac[j], res.perceived_sim[j],
                           res.legs[j], res.pose[j], p[j], res.envelope_hit[j], res.guard[j],
                           res.violation[j])
    return [out[int(i)] for i in members if int(i) in out]


def replay_metrics(trace: Trace, cfg: EnvConfig) -> dict[str, float]:
    """The episode metrics of a replayed episode, summed as the env sums them (one interval
    accumulator per agent step, merged into the episode's), so that they equal the env's
    :meth:`EpisodeBatch.episode_metrics` bit for bit. ``min_margin`` is the leg margin
    (SPMS; nan for another base, whose margins are not in a trace)."""
    p = cfg.sim.perception
    thr = np.array([*p.otolith_threshold, *p.canal_threshold])
    episode = FidelityAccumulator(1, thr)
    interval = FidelityAccumulator(1, thr)
    if np.isfinite(trace.legs).all():
        g = cfg.sim.spms.geometry
        margin = np.minimum(trace.legs - g.leg_min, g.leg_max - trace.legs).min(axis=1)
    else:
        margin = np.full(trace.t.size, np.nan)
    sub = cfg.substeps
    for k in range(trace.t.size):
        if k % sub == 0:
            interval.reset()
        interval.update(trace.perceived_ac[k:k + 1], trace.perceived_sim[k:k + 1],
                        trace.envelope_hit[k:k + 1], trace.guard[k:k + 1],
                        trace.violation[k:k + 1], margin[k:k + 1])
        if k % sub == sub - 1:
            episode.merge(interval)
    return episode.summary().row(0)


# ---------------------------------------------------------------------------------------------
# The evaluation
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EvaluationResult:
    """Everything an evaluation produced (written by
    :func:`washout_gym.train.evaluation.report.write`).

    rows: one :class:`~washout_gym.train.common.episode_row.EpisodeRow` per agent x scenario x
    seed (see the module docstring), agent names as given;
    omct: one per agent x seed x OMCT scenario (channel, omega, k and the responses of
    :func:`washout_gym.train.evaluation.omct.omct_response`); agents: in evaluation order;
    scenarios, families (scenario -> family), split (a split name or ``explicit``), seeds,
    env (the env config every agent ran in); traces: one per agent on ``plot_scenario``
    (first seed) and the env config each agent ran in (``configs``); notes: what the report
    must state (stale oracle entries, replay mismatches); command: how to reproduce."""

    rows: tuple[EpisodeRow, ...]
    omct: tuple[dict[str, Any], ...]
    agents: tuple[AgentInfo, ...]
    scenarios: tuple[str, ...]
    families: dict[str, str]
    split: str
    seeds: tuple[int, ...]
    env: str
    command: str
    plot_scenario: str | None = None
    traces: tuple[Trace, ...] = ()
    configs: dict[str, EnvConfig] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    scenario_config: str | None = None


def load_agents(agent_specs: Sequence[str], trust_checkpoint: bool = False
                ) -> tuple[list[Agent], list[AgentInfo]]:
    """Load the agents of ``agent_specs`` (``[NAME=]KIND[:PATH]``), the reference drive
    first if not among them; their :class:`AgentInfo` (names checked, see :func:`role_of`)."""
    from washout_gym.agents import load_agent, parse_agent_spec

    specs = list(agent_specs)
    parsed = [parse_agent_spec(s) for s in specs]
    if not any(k == "reference" and n == "reference" for n, k, _ in parsed):
        if any(n == "reference" for n, _, _ in parsed):
            raise ConfigError("the name 'reference' belongs to the reference drive")
        specs.insert(0, "reference")
        parsed.insert(0, ("reference", "reference", None))
    seen: set[str] = set()
    infos = []
    for s, (name, kind, _) in zip(specs, parsed):
        if name in seen:
            raise ConfigError(f"two agents are named {name!r}; name them NAME=KIND:PATH")
        seen.add(name)
        role = role_of(name, kind)
        infos.append(AgentInfo(name, kind, role, name if role in ANCHOR_ORDER
                               else pooled_name(name), s))
    return [load_agent(s, trust_checkpoint=trust_checkpoint) for s in specs], infos


def evaluate(agent_specs: Sequence[str], split: str | None = None,
             scenarios: Sequence[str] | None = None, seeds: Sequence[int] = (0,),
             env_config: str | EnvSpec = "pkg:env/spms.yaml",
             scenario_config: str | None = None, plot_scenario: str | None = None,
             plots: bool = True, progress: bool = True,
             command: str | None = None, recordings: Sequence[str | Path] = (),
             output: str | Path = ".", trust_checkpoint: bool = False) -> EvaluationResult:
    """Run every agent on the same scenarios and seeds (module docstring).

    The episodes are those of ``split``, the names ``scenarios`` and the recording files
    ``recordings`` together (:func:`~washout_gym.train.evaluation.splits.select_scenarios`; with
    none of them, the held-out split), from the library of ``scenario_config`` (default: the
    env config's); recordings reach the envs through a scenarios config written into
    ``output``. ``plots``: also replay one scenario per agent for the time-history plots
    (``plot_scenario``, default the first non-OMCT one). ``trust_checkpoint``: allow pickled
    content in agent files (see :func:`washout_gym.agents.load_agent`)."""
    import torch

    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.envs.util.progress import Progress

    seeds = check_seeds(seeds, "--seeds")
    torch.set_num_threads(1)
    spec = env_config if isinstance(env_config, EnvSpec) else EnvSpec(str(env_config))
    if scenario_config is not None:
        block = dict(spec.overrides.get("scenarios") or {})
        block["config"] = scenario_config
        spec = EnvSpec(spec.config, {**spec.overrides, "scenarios": block})
    selection = select_scenarios(spec, split, scenarios, recordings, output)
    spec, names, families = selection.spec, selection.names, selection.families
    split_label = selection.label
    scenario_config = spec.build().scenario_config
    lib = ScenarioLibrary.from_config(scenario_config)
    inputs = {n: omct_input(lib.get(n).params) for n in names}
    if plots and plot_scenario is None:
        plain = [n for n in names if inputs[n] is None]
        plot_scenario = (plain or names)[0]
    elif plot_scenario is not None and plot_scenario not in names:
        raise ScenarioError(f"--plot-scenario {plot_scenario!r} is not among the evaluated "
                            f"scenarios")
    agents, infos = load_agents(agent_specs, trust_checkpoint)
    notes = list(_oracle_notes(agents, spec, names, scenario_config))
    notes += [f"{n}: time base {tb}" for n in names
              if (tb := describe_time_base(lib.get(n))) is not None]
    rows: list[EpisodeRow] = []
    omct_rows: list[dict[str, Any]] = []
    traces: list[Trace] = []
    configs: dict[str, EnvConfig] = {}
    jobs = [(a, s) for a in agents for s in seeds]
    bar = Progress(len(jobs), "evaluate", "agent-seeds", enabled=progress)
    for agent, seed in jobs:
        bar.set_postfix(agent=agent.name, seed=seed)
        cfg = agent_env_config(agent, spec, names, scenario_config)
        configs[agent.name] = cfg
        run = run_batch(agent, cfg, names, seed=int(seed), families=families,
                        progress=progress)
        rows.extend(run.rows)
        if hasattr(agent, "timing_note"):          # the model-predictive agents' solve times
            notes.append(agent.timing_note())
        members = [i for i, n in enumerate(names) if inputs[n] is not None]
        want_plot = plots and seed == seeds[0] and plot_scenario is not None
        if want_plot:
            members.append(names.index(plot_scenario))  # type: ignore[arg-type]
        replayed = replay(run, list(dict.fromkeys(members)))
        notes += _check_replay(run, replayed)
        for tr in replayed:
            inp = inputs[tr.scenario]
            if inp is not None:
                omct_rows.append(_omct_row(agent.name, int(seed), families[tr.scenario],
                                           tr, inp))
            if want_plot and tr.scenario == plot_scenario:
                traces.append(tr.thinned(PLOT_POINTS))
        bar.update(1)
    bar.close()
    cmd = command or ("washout-gym evaluate --agents " + " ".join(agent_specs) +
                      "".join(f" --{k} {v}" for k, v in (
                          ("split", split), ("scenarios", " ".join(scenarios or ())),
                          ("recordings", " ".join(map(str, recordings)))) if v) +
                      " --seeds " + " ".join(str(s) for s in seeds))
    for n in notes:
        warnings.warn(n, EvaluationWarning, stacklevel=2)
    return EvaluationResult(tuple(rows), tuple(omct_rows), tuple(infos), tuple(names),
                            families, split_label, tuple(int(s) for s in seeds), spec.config,
                            cmd, plot_scenario, tuple(traces), configs, tuple(notes),
                            scenario_config)


def _omct_row(agent: str, seed: int, family: str, tr: Trace, inp: OMCTInput
              ) -> dict[str, Any]:
    return {"agent": agent, "seed": seed, "scenario": tr.scenario, "family": family,
            "channel": inp.channel, "k": inp.k, "omega_rad_s": inp.omega,
            **omct_response(tr, inp)}


_COMPARED = ("perceived_error_rms", "envelope_hits", "guard_activations", "stroke_violations",
             "steps")


def _check_replay(run: EpisodeRun, traces: Sequence[Trace]) -> list[str]:
    """A note for every replayed episode whose metrics differ from the env's."""
    by = {r.scenario: r for r in run.rows}
    out = []
    for tr in traces:
        m = replay_metrics(tr, run.cfg)
        bad = [k for k in _COMPARED if m[k] != by[tr.scenario][k]]
        if bad:
            out.append(f"replay of {run.agent} on {tr.scenario} (seed {run.seed}) differs from "
                       f"the env in {bad}: its OMCT numbers and plots are not of the "
                       f"evaluated episode")
    return out


def _oracle_notes(agents: Sequence[Agent], spec: EnvSpec, names: Sequence[str],
                  scenario_config: str | None) -> list[str]:
    """A note for each oracle whose entries are stale for this env and these scenarios."""
    from washout_gym.agents.static import OracleAgent
    from washout_gym.train.tuning.oracle import stale_scenarios

    out = []
    for a in agents:
        if isinstance(a, OracleAgent):
            cfg = spec.build(scenarios={"config": scenario_config} if scenario_config else {})
            stale = stale_scenarios(a.data, cfg, [n for n in names if n in a.vectors])
            if stale:
                out.append(f"{a.name}: {len(stale)} of {len(names)} entries were tuned for "
                           f"another env, physics code or scenario content (e.g. "
                           f"{stale[:3]}); there it is not an upper bound. Rebuild it with "
                           f"`washout-gym tune --oracle`")
    return out


def slug(name: str) -> str:
    """A file-name-safe form of an agent name."""
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)

