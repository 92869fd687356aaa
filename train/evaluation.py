"""Evaluation: every agent on the same scenarios and reset seeds, one results table.

All agents run through the native vector env (one member per scenario, ``reset(seed=seed,
options={"scenario": names})``), which is :class:`~washout_gym.envs.episodes.EpisodeBatch`
like the single env, so the numbers equal the single env's (tested). Each agent runs in the
evaluation's env config (physics, perception, reward); only its exposed action set, if it was
trained on a different one, is taken from the agent.

Per episode, the row holds every metric of SPEC section 6 (from
:meth:`EpisodeBatch.episode_metrics`) plus ``false_cues`` (all channels), ``workspace_use``
(1 - minimum leg margin / the neutral pose's margin) and, for OMCT scenarios, the gain and
phase of the simulator's motion over the aircraft's on the input channel at the test
frequency (a single-bin DFT over the steady part, the second half of the record).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.agents.base import Agent
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.physics.metrics import CHANNELS
from washout_gym.train.run_config import EnvSpec

OMCT_CHANNELS: dict[str, int] = {"surge": 0, "sway": 1, "heave": 2, "roll": 3, "pitch": 4,
                                 "yaw": 5}
"""OMCT input channel -> cue index (fx, fy, fz, p, q, r)."""

_OMCT_NAME = re.compile(r"-(surge|sway|heave|roll|pitch|yaw)-k([+-]?\d+)$")


def omct_info(name: str, family: str) -> tuple[str, float] | None:
    """(channel, omega [rad/s]) of an OMCT scenario name, else None."""
    if "omct" not in family.lower():
        return None
    m = _OMCT_NAME.search(name)
    if m is None:
        return None
    return m.group(1), float(10.0 ** (int(m.group(2)) / 5.0))


def agent_env_config(agent: Agent, base: EnvSpec, names: Sequence[str]) -> EnvConfig:
    """The env an agent is evaluated in: ``base`` (physics, perception, reward) with the
    scenarios ``names``, and what gives the agent's actions their meaning taken from the
    agent's own env spec: its exposed action set (when it differs) and its ``reference``
    parameter set (a residual learner around a tuned set). The reference drive and static
    vectors use ``base``'s."""
    more: dict[str, Any] = {"scenarios": {"names": list(names)}}
    base_cfg = base.build()
    if agent.kind in ("reference", "static") or agent.env_spec is None:
        if agent.action_names is not None and \
                tuple(agent.action_names) != tuple(p.name for p in base_cfg.action) \
                and agent.env_spec is not None:
            more["action"] = _action_override(EnvSpec.from_dict(agent.env_spec).build())
        return base.build(**more)
    own = EnvSpec.from_dict(agent.env_spec).build()
    if tuple(p.name for p in own.action) != tuple(p.name for p in base_cfg.action):
        more["action"] = _action_override(own)
    ref = (agent.env_spec.get("overrides") or {}).get("reference")
    if ref is not None:
        more["reference"] = ref
    return base.build(**more)


def _action_override(cfg: EnvConfig) -> dict[str, Any]:
    return {p.name: {"low": p.low, "high": p.high, "log": p.log} for p in cfg.action}


class _Probe:
    """Wraps the core's step to accumulate OMCT DFT sums and (optionally) full traces."""

    def __init__(self, batch: Any, omct: list[tuple[int, float] | None], trace: bool) -> None:
        self.batch = batch
        core = batch.core
        self.core = core
        self._step = core.step
        self.dt = batch.cfg.sim.dt
        b = batch.batch
        self.lengths = batch.sim_steps_of_episode().copy()
        self.n = np.zeros(b, dtype=np.intp)
        self.omega = np.array([o[1] if o else 0.0 for o in omct])
        self.has = np.array([o is not None for o in omct])
        self.sums = {k: np.zeros((b, 6), dtype=np.complex128) for k in ("ac", "sim")}
        self.means = {k: np.zeros((b, 6)) for k in ("ac", "sim")}
        self.esum = np.zeros(b, dtype=np.complex128)
        self.count = np.zeros(b)
        self.trace = trace
        self.rows: list[dict[str, np.ndarray]] = []
        core.step = self.step

    def step(self, f_ac: np.ndarray, w_ac: np.ndarray) -> Any:
        s = self._step(f_ac, w_ac)
        live = self.n < self.lengths
        if self.has.any():
            use = live & self.has & (self.n >= self.lengths // 2)
            if use.any():
                t = self.n * self.dt
                e = np.where(use, np.exp(-1j * self.omega * t), 0.0)
                ac = np.concatenate([f_ac, w_ac], axis=1)
                sim = np.concatenate([s.f_sim, s.omega_sim], axis=1)
                w = use.astype(np.float64)[:, None]
                self.sums["ac"] += ac * e[:, None]
                self.sums["sim"] += sim * e[:, None]
                self.means["ac"] += ac * w
                self.means["sim"] += sim * w
                self.esum += e
                self.count += use
        if self.trace:
            self.rows.append({
                "live": live.copy(), "t": self.n * self.dt,
                "f_ac": f_ac.copy(), "w_ac": w_ac.copy(),
                "f_sim": s.f_sim.copy(), "w_sim": s.omega_sim.copy(),
                "perceived_ac": s.perceived_ac.copy(), "perceived_sim": s.perceived_sim.copy(),
                "legs": s.base.legs.copy(), "pose": s.base.pose.copy(),
                "params": self.core.params.copy()})
        self.n += 1
        return s

    def omct_result(self, i: int, channel: int) -> tuple[float, float]:
        """(gain [-], phase [deg]) of sim over aircraft on ``channel`` for member i."""
        c = max(self.count[i], 1.0)
        ac = self.sums["ac"][i, channel] - self.means["ac"][i, channel] / c * self.esum[i]
        sim = self.sums["sim"][i, channel] - self.means["sim"][i, channel] / c * self.esum[i]
        if abs(ac) == 0.0:
            return math.nan, math.nan
        h = sim / ac
        return float(abs(h)), float(np.degrees(np.angle(h)))

    def close(self) -> None:
        self.core.step = self._step


@dataclass
class Trace:
    """Sim-step time histories of one episode (arrays over time, first axis)."""

    scenario: str
    agent: str
    t: np.ndarray
    f_ac: np.ndarray
    w_ac: np.ndarray
    f_sim: np.ndarray
    w_sim: np.ndarray
    perceived_ac: np.ndarray
    perceived_sim: np.ndarray
    legs: np.ndarray
    pose: np.ndarray
    params: np.ndarray


def run_episodes(agent: Agent, env_cfg: EnvConfig, names: Sequence[str], seed: int = 0,
                 families: dict[str, str] | None = None, trace: bool = False,
                 progress: bool = False, deterministic: bool = True
                 ) -> list[dict[str, Any]] | tuple[list[dict[str, Any]], list[Trace]]:
    """Run ``agent`` once on each scenario of ``names`` (one vector-env member each) from
    ``reset(seed=seed, options={"scenario": names})``. ``env_cfg`` must pool ``names``.

    Returns one row per scenario (see the module docstring); with ``trace``, also the
    :class:`Trace` of every episode.
    """
    from tqdm import tqdm

    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    names = list(names)
    env = WashoutTuningVectorEnv(len(names), env_cfg)
    agent.bind(env_cfg)
    obs, _ = env.reset(seed=seed, options={"scenario": names})
    batch = env.batch
    fam = families or {}
    omct = [omct_info(n, fam.get(n, "")) for n in names]
    probe = _Probe(batch, [(OMCT_CHANNELS[o[0]], o[1]) if o else None for o in omct], trace)
    base = batch.core.base
    neutral_margin = base.check(base.pose)[0].min(axis=1)
    rows: list[dict[str, Any] | None] = [None] * len(names)
    done = np.zeros(len(names), dtype=bool)
    steps_max = int(batch.horizon.max())
    bar = tqdm(total=steps_max, desc=f"eval {agent.name}", unit="step", leave=False,
               disable=not progress, dynamic_ncols=True)
    try:
        while not done.all():
            a, _ = agent.predict(obs, deterministic=deterministic)
            obs, _, term, trunc, _ = env.step(a)
            ended = (term | trunc) & ~done
            for i in (int(j) for j in np.flatnonzero(ended)):
                m = batch.episode_metrics(i)
                row: dict[str, Any] = {"agent": agent.name, "kind": agent.kind,
                                       "scenario": names[i], "family": fam.get(names[i], ""),
                                       "seed": seed}
                row.update(m)
                row["false_cues"] = float(sum(m[f"false_cues_{c}"] for c in CHANNELS))
                nm = float(neutral_margin[i])
                row["workspace_use"] = 1.0 - m["min_margin"] / nm if nm > 0 else math.nan
                row["terminated"] = bool(term[i])
                oi = omct[i]
                if oi is not None:
                    ch, om = oi
                    g, ph = probe.omct_result(i, OMCT_CHANNELS[ch])
                    row.update({"omct_channel": ch, "omct_omega": om, "omct_gain": g,
                                "omct_phase_deg": ph})
                rows[i] = row
            done |= ended
            bar.update(1)
    finally:
        bar.close()
        probe.close()
    out = [r for r in rows if r is not None]
    if not trace:
        return out
    traces = []
    for k, n in enumerate(names):
        L = int(probe.lengths[k])
        rs = probe.rows[:L]

        def col(key: str, i: int = k, rs: list[dict[str, np.ndarray]] = rs) -> np.ndarray:
            return np.array([r[key][i] for r in rs])

        traces.append(Trace(n, agent.name, col("t"), col("f_ac"), col("w_ac"), col("f_sim"),
                            col("w_sim"), col("perceived_ac"), col("perceived_sim"),
                            col("legs"), col("pose"), col("params")))
    return out, traces


# ---------------------------------------------------------------------------------------------
# The evaluation command
# ---------------------------------------------------------------------------------------------


def evaluate(agent_specs: Sequence[str], split: str = "heldout",
             scenarios: Sequence[str] | None = None, seeds: Sequence[int] = (0,),
             env_config: str | EnvSpec = "env/spms.yaml", output: str | Path = "results/eval",
             plot_scenario: str | None = None, plots: bool = True, progress: bool = True,
             command: str | None = None, trust_checkpoint: bool = False) -> dict[str, Any]:
    """Run every agent on the same scenarios and seeds; write ``results.csv``,
    ``report.md`` and the plots into ``output``. Returns paths and the headline table.
    ``trust_checkpoint``: allow pickled content in agent files (see
    :func:`washout_gym.agents.load_agent`)."""
    import torch
    from tqdm import tqdm

    from washout_gym.agents import load_agent, parse_agent_spec
    from washout_gym.agents.io import atomic_write_csv, atomic_write_json, atomic_write_text
    from washout_gym.envs.errors import ConfigError, ScenarioError
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train import plots as P
    from washout_gym.train.report import headline_table, render_report

    torch.set_num_threads(1)
    spec = env_config if isinstance(env_config, EnvSpec) else EnvSpec(str(env_config))
    base = spec.build()
    lib = ScenarioLibrary.from_config(base.scenario_config)
    if scenarios:
        names = list(dict.fromkeys(scenarios))
        unknown = [n for n in names if n not in lib]
        if unknown:
            raise ScenarioError(f"unknown scenario(s) {unknown}; see `washout-gym scenarios "
                                f"list`")
        split_label = "explicit"
    else:
        names = list(lib.names(split))
        split_label = split
    if not names:
        raise ScenarioError(f"split {split!r} has no scenarios")
    families = {n: lib.entry(n).family for n in names}
    seen: set[str] = set()
    for s in agent_specs:
        nm = parse_agent_spec(s)[0]
        if nm in seen:
            raise ConfigError(f"two agents are named {nm!r}; name them NAME=KIND:PATH")
        seen.add(nm)
    agents = [load_agent(s, trust_checkpoint=trust_checkpoint) for s in agent_specs]
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    jobs = [(a, s) for a in agents for s in seeds]
    bar = tqdm(jobs, desc="evaluate", unit="agent-seed", disable=not progress,
               dynamic_ncols=True)
    for agent, seed in bar:
        bar.set_postfix(agent=agent.name, seed=seed)
        cfg = agent_env_config(agent, spec, names)
        res = run_episodes(agent, cfg, names, seed=int(seed), families=families,
                           progress=progress)
        assert isinstance(res, list)
        rows.extend(res)
    bar.close()
    atomic_write_csv(out / "results.csv", rows, _columns(rows))
    plot_files: list[str] = []
    if plots:
        plot_files = _make_plots(agents, spec, names, families, rows, out, plot_scenario,
                                 int(seeds[0]), P)
    meta = {"agents": [a.name for a in agents], "split": split_label,
            "n_scenarios": len(names), "seeds": list(seeds), "env": spec.config,
            "command": command or "washout-gym evaluate --agents " + " ".join(agent_specs) +
            (f" --split {split}" if not scenarios else " --scenarios " + " ".join(names)) +
            " --seeds " + " ".join(str(s) for s in seeds) + f" --output {output}"}
    report = render_report(rows, meta, plot_files)
    atomic_write_text(out / "report.md", report)
    atomic_write_json(out / "meta.json", meta)
    return {"report": out / "report.md", "csv": out / "results.csv", "rows": rows,
            "headline": headline_table(rows), "plots": plot_files}


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    first = ["agent", "kind", "scenario", "family", "seed", "perceived_error_rms",
             "envelope_hits", "guard_activations", "stroke_violations", "false_cues",
             "episode_return", "workspace_use", "min_margin"]
    rest: dict[str, None] = {}
    for r in rows:
        for k in r:
            if k not in first:
                rest.setdefault(k, None)
    return first + list(rest)


def _make_plots(agents: list[Agent], spec: EnvSpec, names: list[str],
                families: dict[str, str], rows: list[dict[str, Any]], out: Path,
                plot_scenario: str | None, seed: int, P: Any) -> list[str]:
    from washout_gym.envs.errors import ScenarioError

    if plot_scenario is None:
        plain = [n for n in names if omct_info(n, families.get(n, "")) is None]
        plot_scenario = (plain or names)[0]
    elif plot_scenario not in names:
        raise ScenarioError(f"--plot-scenario {plot_scenario!r} is not among the evaluated "
                            f"scenarios")
    traces: list[Trace] = []
    cfgs: dict[str, EnvConfig] = {}
    for agent in agents:
        cfg = agent_env_config(agent, spec, [plot_scenario])
        cfgs[agent.name] = cfg
        res = run_episodes(agent, cfg, [plot_scenario], seed=seed, families=families,
                           trace=True)
        assert isinstance(res, tuple)
        traces.append(res[1][0])
    files = [P.plot_cues(traces, out / "cues.png").name]
    legs = P.plot_legs(traces, cfgs[agents[0].name], out / "legs.png")
    if legs is not None:
        files.append(legs.name)
    for agent, tr in zip(agents, traces):
        if agent.kind not in ("reference",):
            files.append(P.plot_params(tr, cfgs[agent.name],
                                       out / f"params_{_slug(agent.name)}.png").name)
    for agent in agents:
        p = P.plot_omct(rows, agent.name, out / f"omct_{_slug(agent.name)}.png")
        if p is not None:
            files.append(p.name)
    return files


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
