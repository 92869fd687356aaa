"""Per-stage cost of the compiled agent step (``washout-gym benchmark stages``).

The chain of one sim step (:func:`~washout_gym.envs.physics.kernels.step_1`) is run here stage
by stage as *prefixes*: prefix ``k`` runs the first ``k`` stages of :data:`STAGES` on every
member of a batch for a number of sim steps, from a copy of a real episode state: a native
vector env after :data:`WARMUP` agent steps of random actions (the benchmark's pool), which is
the steady state a training run or ``benchmark env`` spends its time in. The state matters:
right after a reset the base is near neutral and the stroke guard never acts, while in the
steady state of random actions it acts in 15-40 % of the sim steps (the pose rides the stroke
ends), at several hundred ns each time. A stage's cost is the time of its prefix minus that of
the prefix before it, per member and sim step [ns]: what adding the stage to the loop
costs, the measure of what fusing or hoisting inside it can gain.

- ``washout``: the FSAA washout (filters, tilt, drift compensation; :mod:`.physics.washout`).
- ``perception_ac``: the canal and otolith models on the aircraft cues.
- ``spms``: the motion base without the stroke guard: limits predicted from the legs, the
  parabolic envelope and acceleration limits, the servo, the cab pose's leg lengths and
  margins (:func:`~washout_gym.envs.physics.motion_base.base_step_1` with the guard off).
- ``guard``: the stroke guard (the same step with the guard on, as configured).
- ``cab_cues``: the cab's specific force and rate at the pilot's head.
- ``perception_sim``: the canal and otolith models on the cab cues.
- ``sums``: the interval's fidelity sums (:func:`~washout_gym.envs.physics.metrics.accumulate_1`).

(The aircraft-cue context features were a ninth stage until they were tabulated per scenario,
:func:`~washout_gym.envs.cue_features.tabulate_into`: their per-agent-step read is now part
of the compiled rest.)

The prefixes are the stages in a loop of their own (it cycles over the episode's rows); the
env runs the same chain in the agent step's loop (:func:`as_run_members`: the rows held at
the scenario's end, the shadow drive's sum, and the motion-command stage, which the prefixes
leave out). That loop, timed alone, is the line "as the env runs" per sim step, and its cost
is what the agent-step parts count as the sim steps: the two can differ by more than the
prefixes' spread, since the compiler inlines and schedules the two loops differently.

Per agent step (per member) it also times the rest of the one compiled call (parameter
mapping, reward, info row, signals and observation: the whole compiled step minus its sim
steps as run), the action check
(:meth:`~washout_gym.envs.episodes.EpisodeBatch.validate_actions`) and the Python around the
compiled call in the vector env's ``step``.

Timings are the best of ``repeats`` short runs (two agent steps of every member by default,
from a freshly copied state, the copy untimed) on one thread, interleaved, so that other
processes on the machine inflate them less than an average would, and each is the thread's
CPU time (``time.thread_time``), not wall time: on a machine with more runnable threads than
cores nearly every run of a few milliseconds loses a time slice, which wall time counts and
CPU time does not (what other processes still cost it, through the shared caches, stays in).
Still, on a loaded machine they are upper bounds, and a marginal cost below the run-to-run
spread (a few ns) can come out negative.

Where the kernel grants hardware counters (:mod:`.counters`), every timing also counts the
thread's user-space instructions and cycles (the fewest of its runs): the instruction counts
are the same whatever else the machine runs, and so are the figures by which two versions of
the step compare on a shared machine.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from washout_gym.envs.episodes import (
    EPISODE,
    EPISODE_MODEL,
    INFO_COLUMNS,
    agent_step_members,
    interval_1,
)
from washout_gym.envs.physics.jit import A1, A3, I8, R2, Record, kernel, records
from washout_gym.envs.physics.kernels import CORE, CORE_MODEL, STEP, TRACE_SIZE, _min_margin
from washout_gym.envs.physics.metrics import accumulate_1
from washout_gym.envs.physics.motion_base import base_step_1, cab_cues_step_1
from washout_gym.envs.physics.perception import vestibular_step_1
from washout_gym.envs.physics.washout import washout_step_1
from washout_gym.train.diagnostics.counters import Counters, open_counters

STAGES: tuple[str, ...] = ("washout", "perception_ac", "spms", "guard", "cab_cues",
                           "perception_sim", "sums")
"""The sim-step stages in chain order (module docstring)."""

_CMD, _PAC, _PSIM, _FSIM, _BASE = (STEP[k].start for k in (
    "command", "perceived_ac", "perceived_sim", "f_sim", "limits_neg"))
_ENV, _GRD, _VIOL = (STEP[k].start for k in ("envelope_hit", "guard", "violation"))
_GUARD = STAGES.index("guard") + 1

_POOL = 64
"""Random actions drawn once and cycled through (as ``benchmark env`` does)."""

WARMUP = 300
"""Agent steps of random actions before the profiled state is copied (module docstring):
several episode lengths of the members' scenarios at the default config, so that members are
spread over their episodes (autoresets included) as in a long run."""

_SETTLE = 50
"""At most this many agent steps more after :data:`WARMUP`, until no member waits for its
autoreset (:func:`profile_stages`)."""


@kernel()
def _prefix_1(m: Record, m_free: Record, r: Record, em: Record, e: Record, bank: Any, n: int,
              upto: int) -> None:  # pragma: no cover - compiled
    """``n`` sim steps of one member through the first ``upto`` stages of :data:`STAGES`
    (``m_free``: the chain's constants with the stroke guard off, for prefixes without it),
    cycling over its episode's bank rows."""
    out, base = r.step, r.base
    bm = m.base if upto >= _GUARD else m_free.base
    for j in range(n):
        k = e.start + (e.k + j) % e.length
        f0, f1, f2 = bank[k, 0], bank[k, 1], bank[k, 2]
        w0, w1, w2 = bank[k, 3], bank[k, 4], bank[k, 5]
        washout_step_1(r.washout, m.g, m.dt, f0, f1, f2, w0, w1, w2, base.pose, base.trig,
                       out, _CMD)
        if upto >= 2:
            vestibular_step_1(r.perception_ac, m.perception, m.g, True, f0, f1, f2, w0, w1,
                              w2, out, _PAC)
        if upto >= 3:
            base_step_1(bm, base, out, _CMD, out, _BASE)
        if upto >= 5:
            cab_cues_step_1(r.cues, m.cues, base, out, _FSIM)
        if upto >= 6:
            vestibular_step_1(r.perception_sim, m.perception, m.g, True, out[_FSIM],
                              out[_FSIM + 1], out[_FSIM + 2], out[_FSIM + 3], out[_FSIM + 4],
                              out[_FSIM + 5], out, _PSIM)
        if upto >= 7:
            accumulate_1(e.interval, m.inv_thr, m.thr, out, _PAC, out, _PSIM,
                         out[_ENV] != 0.0, out[_GRD] != 0.0, out[_VIOL] != 0.0,
                         _min_margin(out))


_MODELS, _CORES = records(CORE_MODEL), records(CORE)


@kernel((_MODELS, _CORES, records(EPISODE), R2, A1, I8, A3))
def as_run_members(cm: np.ndarray, cs: np.ndarray, es: np.ndarray, bank: Any, shadow: Any,
                   n: int, no_trace: Any) -> None:  # pragma: no cover - compiled
    """``n`` sim steps of every member as the agent step runs them, on one thread: the env's
    own loop (:func:`~washout_gym.envs.episodes.interval_1`: the whole chain with its sums, on
    the episode's rows, the last one held past its end, and the shadow drive's sum), without
    the rest of the agent step; ``no_trace`` an empty ``(0, 0, TRACE_SIZE)`` array."""
    for b in range(cs.shape[0]):
        e = es[b]
        interval_1(cm[0], cs[b], e, bank, shadow, n, no_trace, b)
        e.k += n


@kernel((_MODELS, _MODELS, _CORES, records(EPISODE_MODEL), records(EPISODE), R2, I8, I8))
def prefix_members(cm: np.ndarray, cm_free: np.ndarray, cs: np.ndarray, em: np.ndarray,
                   es: np.ndarray, bank: Any, n: int,
                   upto: int) -> None:  # pragma: no cover - compiled
    """:func:`_prefix_1` for every member, on one thread."""
    for b in range(cs.shape[0]):
        _prefix_1(cm[0], cm_free[0], cs[b], em[0], es[b], bank, n, upto)


def best_of(runs: list[tuple[Callable[[], Any], Callable[[Any], None]]],
             repeats: int, counters: Counters | None = None,
             samples: list[list[dict[str, float]]] | None = None
             ) -> tuple[list[float], list[dict[str, float]]]:
    """The shortest of ``repeats`` timed calls [s] of each ``run(setup())`` of ``runs`` (the
    setup, e.g. copying the state, untimed; one untimed call first), the calls interleaved
    round-robin so that a busy spell of the machine hits them all alike; with ``counters``
    also the fewest counts of each event per run (else empty mappings), and with ``samples``
    (a list) every counted call's counts appended to ``samples[i]`` for run ``i``."""
    for setup, run in runs:
        run(setup())
    best = [float("inf")] * len(runs)
    counts: list[dict[str, float]] = [{} for _ in runs]
    if samples is not None:
        samples[:] = [[] for _ in runs]
    for _ in range(max(1, repeats)):
        for i, (setup, run) in enumerate(runs):
            arg = setup()
            if counters is not None:
                counters.reset()
            t0 = time.thread_time()
            run(arg)
            best[i] = min(best[i], time.thread_time() - t0)
            got = counters.read() if counters is not None else None
            for k, v in (got or {}).items():   # None: the counters were time-shared
                counts[i][k] = min(counts[i].get(k, float("inf")), float(v))
            if got and samples is not None:
                samples[i].append({k: float(v) for k, v in got.items()})
    return best, counts


def _warm_up(venv: Any, pool: np.ndarray, warmup: int) -> tuple[int, int]:
    """Step ``venv`` ``warmup`` agent steps with ``pool``'s actions, then on (at most
    :data:`_SETTLE` more) until no member waits for its autoreset; returns the steps taken and
    the members still waiting then (0 unless episodes of one agent step keep ending).
    Members whose episode ended in the last step would be reset by the next one; profiled
    from a copy of the state they would instead fly on past their scenario's end, where the
    cue features are stepped live (a path no training step takes). The members' episodes
    start together, so many end in the same step: at N = 256 and 300 agent steps, 75 members
    (those of the 30-s scenarios)."""
    taken = 0
    for _ in range(max(0, int(warmup))):
        venv.step(pool[taken % _POOL])
        taken += 1
    for _ in range(_SETTLE):
        if not venv.resets_pending().any():
            break
        venv.step(pool[taken % _POOL])
        taken += 1
    return taken, int(venv.resets_pending().sum())


def profile_stages(num_envs: int = 256, agent_steps: int = 2, repeats: int = 40,
                   seed: int = 0, warmup: int = WARMUP, count: bool = True,
                   **overrides: Any) -> dict[str, Any]:
    """The per-stage costs of the module docstring for a native vector env of ``num_envs``
    members (config ``overrides`` as the env takes them; one thread), as a JSON-ready mapping:
    ``sim_step_ns`` ``{stage: ns per member and sim step}``, ``sim_step_total_ns`` (the whole
    prefix), ``sim_step_as_run_ns`` (the chain in the agent step's loop,
    :func:`as_run_members`), ``agent_step_ns`` ``{part: ns per member and agent step}``
    (``sim_steps``: ``substeps`` times the sim step as run; ``compiled_rest``;
    ``action_check``; ``python``) and ``agent_step_total_ns`` (the vector env's ``step``),
    with ``num_envs``, ``substeps``, ``agent_steps`` (each timing's length), ``repeats``,
    ``warmup`` (agent steps of random actions before the state is copied: ``warmup`` and as
    many more, at most :data:`_SETTLE`, as it took until no member waited for its autoreset),
    ``resets_pending`` (the members still waiting then, 0 but for very short episodes) and
    ``guard_fraction`` (the share of the profiled sim steps in which the stroke guard acted).
    With ``count`` and counters granted (:mod:`.counters`), the same split per event:
    ``sim_step_instructions``, ``sim_step_total_instructions``,
    ``sim_step_as_run_instructions``, ``agent_step_instructions``,
    ``agent_step_total_instructions`` (per member; the fewest of the runs), and so for
    ``cycles``."""
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    sim = dict(overrides.pop("sim", {}) or {})
    sim["threads"] = 1
    venv = WashoutTuningVectorEnv(num_envs=num_envs, sim=sim, **overrides)
    venv.reset(seed=seed)
    batch = venv.batch
    d = int(np.prod(venv.single_action_space.shape or ()))
    rng = np.random.default_rng(seed)
    pool = rng.uniform(-1.0, 1.0, (_POOL, num_envs, d)).astype(np.float32)
    taken, pending = _warm_up(venv, pool, warmup)
    acts = pool[[(taken + j) % _POOL for j in range(agent_steps)]]
    core = batch.core
    cs0, es0 = core.state.copy(), batch.state.copy()    # every timing starts from this state
    free = core.model.copy()
    free["base"]["guard"] = False
    sub = batch.substeps
    n_sim = agent_steps * sub
    per_sim = 1e9 / (num_envs * n_sim)

    def states() -> tuple[np.ndarray, np.ndarray]:
        es = es0.copy()
        es["horizon"] = np.iinfo(np.int64).max // 2     # no episode ends inside the timing
        return cs0.copy(), es

    def prefix(upto: int) -> Callable[[Any], None]:
        def run(st: tuple[np.ndarray, np.ndarray]) -> None:
            prefix_members(core.model, free, st[0], batch.model, st[1], batch.bank.data,
                           n_sim, upto)
        return run

    valid = [batch.validate_actions(a) for a in acts]
    obs = np.empty((num_envs, batch.obs_dim), dtype=np.float32)
    info = np.empty((num_envs, len(INFO_COLUMNS)))
    no_trace = np.zeros((0, 0, TRACE_SIZE))

    def as_run(st: tuple[np.ndarray, np.ndarray]) -> None:
        as_run_members(core.model, st[0], st[1], batch.bank.data, batch.shadow, n_sim,
                       no_trace)

    def compiled(st: tuple[np.ndarray, np.ndarray]) -> None:
        for v in valid:
            agent_step_members(core.model, st[0], batch.model, st[1], batch.bank.data,
                               batch.shadow, batch.feature_table, batch.feature_ends,
                               v.action, v.changed, v.lin, v.pre, obs, info, no_trace)

    def check(_: Any) -> None:
        for a in acts:
            batch.validate_actions(a)

    def env_steps(_: Any) -> None:
        for a in acts:
            venv.step(a)

    def nothing() -> None:
        return None

    def restored() -> None:
        core.state[:] = cs0               # the env back at the copied state (as warm in the
        batch.state[:] = es0              # cache as the copies the other timings start from)
        venv.cancel_autoreset()

    probe = states()
    before = probe[1]["episode"]["counts"].copy()
    compiled(probe)
    grown = probe[1]["episode"]["counts"] - before      # the profiled sim steps' counts
    counters = open_counters() if count else None
    try:
        times, counts = best_of([(states, lambda st: None),
                                  *((states, prefix(k)) for k in range(1, len(STAGES) + 1)),
                                  (states, as_run), (states, compiled), (nothing, check),
                                  (restored, env_steps)],
                                 repeats, counters)
    finally:
        if counters is not None:
            counters.close()
    per_agent = 1e9 / (num_envs * agent_steps)
    stages, total_sim, as_run_sim, agent, total_agent = _split(times, sub, per_sim, per_agent)
    out: dict[str, Any] = {
        "num_envs": num_envs, "substeps": sub, "agent_steps": agent_steps, "repeats": repeats,
        "sim_step_ns": stages, "sim_step_total_ns": total_sim,
        "sim_step_as_run_ns": as_run_sim, "agent_step_ns": agent,
        "agent_step_total_ns": total_agent, "warmup": taken, "resets_pending": pending,
        "guard_fraction": float(grown[:, 2].sum() / max(grown[:, 0].sum(), 1.0))}
    events = set.intersection(*(set(c) for c in counts)) if counts else set()
    for event in sorted(events):
        st, tot, run, ag, tot_ag = _split([c[event] for c in counts], sub, per_sim / 1e9,
                                          per_agent / 1e9)
        out[f"sim_step_{event}"], out[f"sim_step_total_{event}"] = st, tot
        out[f"sim_step_as_run_{event}"] = run
        out[f"agent_step_{event}"], out[f"agent_step_total_{event}"] = ag, tot_ag
    return out


def _split(values: list[float], sub: int, scale_sim: float, scale_agent: float
           ) -> tuple[dict[str, float], float, float, dict[str, float], float]:
    """One measure of :func:`profile_stages`' runs (the empty run, the prefixes, the sim steps
    as run, the compiled step, the action check, the env steps) as its stage costs per member
    sim step, their total, the sim step as the agent step runs it, the agent-step parts per
    member agent step and the env step's whole."""
    n = len(STAGES) + 1
    prefix_v = values[:n]
    v_as_run, v_compiled, v_check, v_env = values[n:]
    stages = {s: scale_sim * (prefix_v[i + 1] - prefix_v[i]) for i, s in enumerate(STAGES)}
    total_sim = scale_sim * (prefix_v[-1] - prefix_v[0])
    as_run = scale_sim * (v_as_run - prefix_v[0])
    agent = {"sim_steps": sub * as_run,
             "compiled_rest": scale_agent * v_compiled - sub * as_run,
             "action_check": scale_agent * v_check,
             "python": scale_agent * (v_env - v_compiled - v_check)}
    return stages, total_sim, as_run, agent, scale_agent * v_env


def format_stages(p: dict[str, Any]) -> str:
    """The table ``washout-gym benchmark stages`` prints for one :func:`profile_stages` (with
    instruction and cycle columns where the profile has the counts)."""
    counted = "sim_step_instructions" in p
    lines = [f"compiled step per stage, N = {p['num_envs']}, one thread, best of "
             f"{p['repeats']} (per member; a sim step's stages as marginal costs"
             + ("; instructions and cycles: user space, the fewest of the runs)" if counted
                else ")")]
    extra = f" {'instructions':>13} {'cycles':>9}" if counted else ""

    def counts(kind: str, key: str | None) -> str:
        if not counted:
            return ""
        if key is None:
            return (f" {p[f'{kind}_total_instructions']:>13.0f}"
                    f" {p[f'{kind}_total_cycles']:>9.0f}")
        return (f" {p[f'{kind}_instructions'][key]:>13.0f}"
                f" {p[f'{kind}_cycles'][key]:>9.0f}")

    lines.append(f"  {'sim-step stage':<16} {'ns/member-sim-step':>19} {'share':>7}{extra}")
    tot = p["sim_step_total_ns"]
    for s, v in p["sim_step_ns"].items():
        lines.append(f"  {s:<16} {v:>19.1f} {100 * v / tot:>6.1f}%{counts('sim_step', s)}")
    lines.append(f"  {'sim step total':<16} {tot:>19.1f} {'':>7}{counts('sim_step', None)}")
    run = p["sim_step_as_run_ns"]
    run_counts = "" if not counted else (f" {p['sim_step_as_run_instructions']:>13.0f}"
                                         f" {p['sim_step_as_run_cycles']:>9.0f}")
    lines.append(f"  {'as the env runs':<16} {run:>19.1f} {'':>7}{run_counts}   (the whole "
                 f"chain in the agent step's own loop: the sim steps below)")
    lines.append(f"  {'agent-step part':<16} {'ns/member-agent-step':>19} {'share':>7}{extra}")
    at = p["agent_step_total_ns"]
    for s, v in p["agent_step_ns"].items():
        name = f"{s} (x{p['substeps']})" if s == "sim_steps" else s
        lines.append(f"  {name:<16} {v:>19.1f} {100 * v / at:>6.1f}%"
                     f"{counts('agent_step', s)}")
    lines.append(f"  {'vector env step':<16} {at:>19.1f} {'':>7}{counts('agent_step', None)}"
                 f"   ({1e9 / at:,.0f} member-agent-steps/s; guard active in "
                 f"{100 * p['guard_fraction']:.1f} % of the profiled sim steps, after "
                 f"{p['warmup']} agent steps of random actions"
                 + (f"; {p['resets_pending']} members still waiting for their autoreset, "
                    f"profiled past their scenarios' ends" if p.get("resets_pending") else "")
                 + ")")
    return "\n".join(lines)
