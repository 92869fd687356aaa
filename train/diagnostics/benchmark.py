"""Throughput benchmarks, each beside Gymnasium's CartPole measured in the same process (so the
ratio, not the absolute number, is what travels between machines and survives a loaded one).

- :func:`bench_core`: full-chain sim steps per second of the physics core (washout + limiter
  + base + cues + perception + fidelity sums) at several batch sizes, beside
  ``CartPoleVectorEnv`` steps per second.
- :func:`bench_single`: agent steps per second of the single env through ``gymnasium.make``,
  beside ``CartPole-v1``.
- :func:`bench_vector`: agent steps per second of the native vector env at several sizes and
  thread counts, beside ``CartPoleVectorEnv`` of the same size.
- :func:`bench_population`: the policy search's population scorer
  (:class:`~washout_gym.train.tuning.policy_search.PopulationScorer`: K linear policies x S
  scenarios as one vector env, the policies applied batched): the member agent steps its
  episodes flew per second, beside ``CartPoleVectorEnv`` of K x S members.
- :func:`ppo_env_share`: the fraction of an SB3 PPO training run's wall time spent in the env
  (``configs/train/ppo.yaml``'s setup: its members, policy, hyperparameters and reward
  normalisation).

Actions are random by default (a new seeded draw every agent step, as in training, so that
the parameter mapping and the discretisation run every step); ``actions="constant"`` holds one
seeded draw. Each pair is measured ``repeats`` times interleaved and the best rate of each side
kept, which makes the ratio robust to other processes on the machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

ACTIONS = ("random", "constant")
POOL = 64
"""Pre-drawn actions cycled through (drawing them inside the timed loop would time numpy)."""


def rate(fn: Callable[[int], int], seconds: float) -> float:
    """Items per second of ``fn(n) -> items`` over at least ``seconds`` of wall time."""
    fn(2)  # warm up
    n, elapsed, items = 4, 0.0, 0
    while elapsed < seconds:
        t0 = time.perf_counter()
        items = fn(n)
        elapsed = time.perf_counter() - t0
        if elapsed < seconds:
            n *= 2
    return items / elapsed


def paired_rates(a: Callable[[int], int], b: Callable[[int], int], seconds: float,
                 repeats: int = 2) -> tuple[float, float]:
    """The best of ``repeats`` interleaved measurements of ``a`` and of ``b``."""
    ra, rb = 0.0, 0.0
    for _ in range(max(1, repeats)):
        ra = max(ra, rate(a, seconds))
        rb = max(rb, rate(b, seconds))
    return ra, rb


def action_pool(kind: str, shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    """``(POOL, *shape)`` float32 actions in [-1, 1]: seeded draws, or one draw repeated."""
    if kind not in ACTIONS:
        raise ValueError(f"actions must be one of {list(ACTIONS)}, got {kind!r}")
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, (POOL, *shape)).astype(np.float32)
    if kind == "constant":
        a[:] = a[0]
    return a


_BUSY_LOOP = """
import os, sys
parent = int(sys.argv[1])
while os.getppid() == parent:      # ends by itself when the benchmark is gone
    for _ in range(200_000):
        pass
"""
"""A busy process: pure Python spinning on one core until it is ended, or (checked every
few milliseconds) its parent has gone (so that a benchmark killed outright leaves none)."""


class BusyProcesses:
    """``k`` busy processes (one core each, at the benchmark's own priority) while the
    ``with`` block runs, ended on leaving it however it is left (an exception, Ctrl-C).

    Args:
        k: how many (0: none).
    """

    def __init__(self, k: int) -> None:
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ValueError(f"busy processes must be a whole number >= 0, got {k!r}")
        self.k = k
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> BusyProcesses:
        try:
            for _ in range(self.k):
                self.procs.append(subprocess.Popen(
                    [sys.executable, "-c", _BUSY_LOOP, str(os.getpid())],
                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL))
            time.sleep(0.2 if self.k else 0.0)   # let them start spinning
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End every busy process started (terminate, then kill after 2 s) and reap it."""
        for p in self.procs:
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.procs = []

    def alive(self) -> int:
        """How many of them are running."""
        return sum(p.poll() is None for p in self.procs)


def max_threads() -> int:
    """The thread count of ``sim.threads: 0`` (:func:`washout_gym.envs.physics.jit.threads`:
    ``$WASHOUT_GYM_THREADS``, else every core the process may use)."""
    from washout_gym.envs.physics.jit import threads

    return threads(0)


def _core_runner(B: int, threads: int, guard: list[int]) -> Callable[[int], int]:
    """``run(n)``: n agent intervals (10 sim steps) of a core of ``B`` members; counts guard
    activations into ``guard``."""
    from washout_gym.envs.config import SimConfig, load_washout
    from washout_gym.envs.physics.core import MotionCueingCore, bank_of
    from washout_gym.envs.physics.metrics import new_sums

    sim = SimConfig(threads=threads)
    core = MotionCueingCore(B, sim, load_washout())
    rng = np.random.default_rng(0)
    T, sub = 512, 10
    t = np.arange(T) * sim.dt
    phase = rng.uniform(0, 2 * np.pi, (B, 6))
    # 0.05 g and 3 deg/s on every axis at once: the limiter and the guard act now and then
    f = 0.5 * np.sin(1.3 * t[None, :, None] + phase[:, None, :3])
    f[..., 2] -= sim.g
    w = 0.05 * np.sin(0.9 * t[None, :, None] + phase[:, None, 3:])
    bank, rows, _ = bank_of(f, w)
    steps = np.full(B, sub, dtype=np.int64)

    def run(n: int) -> int:
        sums = new_sums(B)
        for k in range(n):
            core.advance(bank, rows + (k * sub) % (T - sub), steps, sums)
        guard[0] += int(sums["counts"][:, 2].sum())
        guard[1] += n * B * sub
        return n * B * sub

    return run


def _cartpole_vector_runner(N: int) -> Callable[[int], int]:
    """``run(n)``: n steps of ``CartPoleVectorEnv(N)`` with pre-drawn random actions."""
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    cart = CartPoleVectorEnv(num_envs=N)
    cart.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 2, (POOL, N))

    def run(n: int) -> int:
        for k in range(n):
            cart.step(acts[k % POOL])
        return n * N

    return run


def bench_core(batches: list[int], seconds: float, threads: int = 1,
               repeats: int = 2) -> list[dict[str, Any]]:
    """Sim steps per second of :meth:`MotionCueingCore.advance` (agent intervals of 10 sim
    steps with the fidelity sums), moderate manoeuvring on every axis, constant parameters,
    beside ``CartPoleVectorEnv`` of the same size."""
    rows = []
    for B in batches:
        guard = [0, 0]
        r_core, r_cart = paired_rates(_core_runner(B, threads, guard),
                                      _cartpole_vector_runner(B), seconds, repeats)
        rows.append({"batch": B, "threads": threads, "core_sim_steps_per_s": r_core,
                     "cartpole_vector_steps_per_s": r_cart, "ratio": r_core / r_cart,
                     "guard_fraction": guard[0] / max(guard[1], 1)})
    return rows


def bench_single(seconds: float, actions: str = "random", repeats: int = 2) -> dict[str, Any]:
    """Agent steps per second of the single env via ``gymnasium.make`` beside CartPole-v1:
    each the best of ``repeats`` measurements; ``ratio``, the two rates over :data:`SLICES`
    interleaved slices (:func:`interleaved_rates`), ``ratio_of_best``, that of the best
    rates (which can pair a fast minute of the machine with a slow one)."""
    import gymnasium as gym

    import washout_gym.envs  # noqa: F401 - registers the ids

    def runner(env_id: str) -> Callable[[int], int]:
        env = gym.make(env_id)
        env.reset(seed=0)
        space = env.action_space
        if isinstance(space, gym.spaces.Box):
            pool: Any = action_pool(actions, space.shape)
        else:
            pool = np.random.default_rng(0).integers(0, 2, POOL)
            if actions == "constant":
                pool[:] = pool[0]

        def run(n: int) -> int:
            for k in range(n):
                _, _, term, trunc, _ = env.step(pool[k % POOL])
                if term or trunc:
                    env.reset()
            return n

        return run

    run_w, run_c = runner("washout_gym.envs:SPMSWashout-v0"), runner("CartPole-v1")
    rw, rc = paired_rates(run_w, run_c, seconds, repeats)
    slice_s = min(SLICES[1], seconds)
    iw, ic = interleaved_rates([run_w, run_c], [rw, rc], slice_s)
    return {"washout_agent_steps_per_s": rw, "cartpole_steps_per_s": rc, "ratio": iw / ic,
            "ratio_of_best": rw / rc, "actions": actions}


def _vector_runner(N: int, threads: int, actions: str,
                   runners: list[Any]) -> Callable[[int], int]:
    """``run(n)``: n agent steps of the native vector env (``sim.threads``); its core's
    :class:`~washout_gym.envs.physics.jit.MemberRunner` appended to ``runners``."""
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    venv = WashoutTuningVectorEnv(num_envs=N, sim={"threads": threads})
    venv.reset(seed=0)
    pool = action_pool(actions, (N, int(np.prod(venv.single_action_space.shape or ()))))
    runners.append(venv.batch.core.runner)

    def run(n: int) -> int:
        for k in range(n):
            venv.step(pool[k % POOL])
        return n * N

    return run


SLICES = (24, 0.05)
"""The ratios of :func:`bench_single` and :func:`bench_vector` (against the peer and against
one thread): this many interleaved slices per measurement, of about this many seconds each
(at most a measurement's ``seconds``)."""


def interleaved_rates(runs: list[Callable[[int], int]], rates: list[float], slice_s: float,
                      slices: int = SLICES[0],
                      clock: Callable[[], float] = time.perf_counter) -> list[float]:
    """Items per second of each of ``runs`` (``run(n) -> items``, ``n`` steps) over ``slices``
    interleaved rounds (:func:`interleaved`, timed by ``clock`` [s]), each run's slice sized
    to about ``slice_s`` seconds from ``rates`` [steps/s] (a measured rate of it)."""
    items, spent = interleaved(runs, [max(1, int(r * slice_s)) for r in rates], slices, clock)
    return [i / t for i, t in zip(items, spent)]


def interleaved(runs: list[Callable[[int], int]], steps: list[int], slices: int,
                clock: Callable[[], float] = time.perf_counter
                ) -> tuple[list[int], list[float]]:
    """The items and the seconds of each of ``runs`` (``run(n) -> items``) over ``slices``
    rounds of ``run(steps[i])`` each, in turn (the order reversed every other round): a change
    of the machine's speed slower than one round falls on all of them alike. ``clock``: the
    timer [s]."""
    items, spent = [0] * len(runs), [0.0] * len(runs)
    for k in range(slices):
        for i in (range(len(runs)) if k % 2 == 0 else reversed(range(len(runs)))):
            t0 = clock()
            items[i] += runs[i](steps[i])
            spent[i] += clock() - t0
    return items, spent


def bench_vector(batches: list[int], threads: list[int], seconds: float,
                 actions: str = "random", repeats: int = 2) -> list[dict[str, Any]]:
    """Agent steps per second of the native vector env (``sim.threads`` each of ``threads``;
    0 the adaptive default) beside ``CartPoleVectorEnv`` of the same size, measured in the
    same run: for each size, every thread count and CartPole in turn, ``repeats`` times, the
    best of each kept (so the thread counts are compared under the same load);
    ``parallel_fraction``: the share of its calls that ran on several threads. Then every
    thread count and CartPole again in :data:`SLICES` interleaved slices (:func:`interleaved`;
    the ratio of the best rates can pair a fast minute of the machine with a slow one, kept
    as ``ratio_of_best``): ``ratio``, the row's rate over CartPole's in those slices; with 1
    among ``threads``, ``vs_one_thread``, the row's rate over one thread's, and from the same
    slices
    ``compiled_vs_one_thread``, the same ratio for the compiled call alone (its
    :class:`~washout_gym.envs.physics.jit.MemberRunner`'s time), and ``compiled_share``, the
    compiled call's share of the row's step time (the rest is the Python around it, which
    runs on one thread)."""
    rows = []
    for N in batches:
        run_c = _cartpole_vector_runner(N)
        runners: list[Any] = []
        runs = [_vector_runner(N, th, actions, runners) for th in threads]
        best, best_c = [0.0] * len(threads), 0.0
        for _ in range(max(1, repeats)):
            for i, run in enumerate(runs):
                best[i] = max(best[i], rate(run, seconds))
            best_c = max(best_c, rate(run_c, seconds))
        paired: list[dict[str, float]] = [{} for _ in threads]
        before = [r.seconds for r in runners]
        slice_s = min(SLICES[1], seconds)             # a short benchmark, short slices
        # every thread count and CartPole in interleaved slices: the ratios of the rows
        items, spent = interleaved([*runs, run_c], [max(1, int(b * slice_s / N))
                                                    for b in [*best, best_c]], SLICES[0])
        rates = [i / t for i, t in zip(items, spent)]
        compiled = [r.seconds - b for r, b in zip(runners, before)]
        for i, p in enumerate(paired):
            p["ratio"] = rates[i] / rates[-1]
        if 1 in threads:
            j = threads.index(1)
            for i, p in enumerate(paired):
                p["vs_one_thread"] = rates[i] / rates[j]
                p["slice_s"] = slice_s
                if compiled[i] > 0 and compiled[j] > 0:   # batches large enough for threads
                    p["compiled_vs_one_thread"] = (items[i] / compiled[i]) / \
                        (items[j] / compiled[j])
                    p["compiled_share"] = compiled[i] / spent[i]
        for th, rv, r, p in zip(threads, best, runners, paired):
            rows.append({"num_envs": N, "threads": th, "washout_agent_steps_per_s": rv,
                         "cartpole_vector_steps_per_s": best_c, "ratio_of_best": rv / best_c,
                         "per_member_us": 1e6 / rv, "actions": actions,
                         "parallel_fraction": r.parallel_calls / max(r.calls, 1), **p})
    return rows


def bench_population(population: int, scenarios: int, seconds: float,
                     config: str = "pkg:tune/policy.yaml", seed: int = 0,
                     repeats: int = 2) -> dict[str, Any]:
    """The population scorer's throughput: ``population`` random linear policies (weights
    ~ N(0, 0.05²), as the search's first generation) x the first ``scenarios`` scenarios of
    the env of the policy-search config ``config`` (its ``env:`` spec: decision interval and
    episode window as the search flies them), every episode flown to its end (members whose
    episode ended earlier restart and are stepped on until the last one ends, as in the
    search: their steps do not count). ``member_agent_steps_per_s`` counts the agent steps of
    the episodes flown (``member_sim_steps_per_s`` their sim steps);
    ``cartpole_vector_steps_per_s`` is ``CartPoleVectorEnv`` of ``population x scenarios``
    members in the same run (best of ``repeats`` each, the two in turn); ``ratio``, the two
    rates over :data:`SLICES` interleaved slices (:func:`interleaved`; one scoring each, and
    CartPole's as long), ``ratio_of_best``, that of the best rates."""
    from washout_gym.agents.policy import action_entry_names, feature_index
    from washout_gym.envs.episodes import scenario_pool
    from washout_gym.train.tuning.policy_search import PopulationScorer, read_policy_config

    if population < 1 or scenarios < 1:
        raise ValueError(f"population and scenarios must be >= 1, got {population}, "
                         f"{scenarios}")
    pc = read_policy_config(config)
    cfg = pc.env.build()
    names = scenario_pool(cfg)[:scenarios]
    index = feature_index(cfg, pc.features)
    n_a = len(action_entry_names(cfg))
    rng = np.random.default_rng(seed)
    w = rng.normal(0.0, 0.05, (population, n_a, index.size))
    b = np.zeros((population, n_a))
    scorer = PopulationScorer(cfg, names, population, index, np.zeros(index.size),
                              np.ones(index.size))
    sub = scorer.env.batch.substeps
    members = population * len(names)

    def run(n: int) -> int:
        return sum(int(scorer(w, b)["steps"].sum()) for _ in range(n)) // sub

    run_c = _cartpole_vector_runner(members)
    best, best_c = 0.0, 0.0
    for _ in range(max(1, repeats)):
        best = max(best, rate(run, seconds))
        best_c = max(best_c, rate(run_c, seconds))
    # the interleaved slices: one scoring each (run(n) is n scorings), CartPole as long
    scoring_s = run(1) / best                                   # [s]
    items, spent = interleaved([run, run_c], [1, max(1, int(best_c * scoring_s / members))],
                               SLICES[0])
    return {"population": population, "scenarios": len(names), "members": members,
            "member_agent_steps_per_s": best, "member_sim_steps_per_s": best * sub,
            "sim_steps_per_agent_step": sub, "cartpole_vector_steps_per_s": best_c,
            "ratio": (items[0] / spent[0]) / (items[1] / spent[1]),
            "ratio_of_best": best / best_c, "per_member_us": 1e6 / best}


def cores_free(n_threads: int, seconds: float = 0.5) -> float:
    """How much faster ``n_threads`` threads run a pure compute kernel than one thread, now
    (``n_threads`` on an idle machine; about 1 when the other cores are busy): the ceiling of
    any thread speedup measured in the same run."""
    from washout_gym.envs.physics.jit import pool_size

    n_threads = max(1, min(n_threads, pool_size()))
    x = np.zeros(n_threads)
    n = 1

    def spin_all(m: int, k: int) -> float:
        import numba

        numba.set_num_threads(k)
        t0 = time.perf_counter()
        _spin(x[:k], m)
        return time.perf_counter() - t0

    while spin_all(n, 1) < seconds / 4:
        n *= 2
    one = min(spin_all(n, 1) for _ in range(2))
    many = min(spin_all(n, n_threads) for _ in range(2)) / n_threads
    return one / many if many > 0 else float("nan")


def parallel_region_us(gaps_us: tuple[float, ...] = (0.0, 100.0, 1000.0, 5000.0),
                       calls: int = 200) -> dict[str, float]:
    """The cost [us] of starting one (empty) parallel region over all threads, after each idle
    gap of ``gaps_us`` since the last one (median of ``calls``): how long the OpenMP layer's
    idle threads take to answer. Polling threads answer in a few microseconds; sleeping ones
    must be woken (tens of microseconds where the idle CPU is halted, as in a virtual machine).
    The wait policy is the process's (``$OMP_WAIT_POLICY``, ``$GOMP_SPINCOUNT``; the package
    sets them, :mod:`washout_gym.envs.physics.jit`)."""
    import numba

    from washout_gym.envs.physics.jit import pool_size

    numba.set_num_threads(pool_size())
    x = np.zeros(max(64, 16 * pool_size()))
    _region(x)
    out = {}
    for gap in gaps_us:
        times = []
        for _ in range(calls):
            t1 = time.perf_counter()
            while time.perf_counter() - t1 < gap * 1e-6:
                pass
            t0 = time.perf_counter()
            _region(x)
            times.append(time.perf_counter() - t0)
        out[f"{gap:g}"] = float(np.median(times) * 1e6)
    return out


def _region_kernel() -> Callable[..., None]:
    import numba

    @numba.njit(parallel=True, cache=True)
    def region(x: np.ndarray) -> None:  # pragma: no cover - compiled
        for i in numba.prange(x.shape[0]):
            x[i] += 1.0

    return region


_region = _region_kernel()


def _spin_kernel() -> Callable[..., None]:
    import numba

    @numba.njit(parallel=True, cache=True)
    def spin(x: np.ndarray, n: int) -> None:  # pragma: no cover - compiled
        for i in numba.prange(x.shape[0]):
            acc = 0.0
            for j in range(n * 100_000):
                acc += np.sin(acc + j * 1e-9)
            x[i] = acc

    return spin


_spin = _spin_kernel()


class _StepTally:
    """Calls of an env step, their wall time and (where :mod:`.counters` are granted) the
    calling thread's user-space instructions and cycles."""

    def __init__(self, counters: Any) -> None:
        self.counters = counters
        self.calls, self.seconds, self.last = 0, 0.0, 0.0
        self.counted, self.instructions, self.cycles = 0, 0, 0

    def time(self, fn: Callable[[], Any]) -> Any:
        """``fn()``, timed (``last``: its seconds; the counters' own calls are outside) and
        counted."""
        c = self.counters
        if c is not None:
            c.reset()
        t0 = time.perf_counter()
        r = fn()
        self.last = time.perf_counter() - t0
        self.seconds += self.last
        self.calls += 1
        got = c.read() if c is not None else None
        if got is not None:                   # None: time-shared counters, not counted
            self.counted += 1
            self.instructions += got["instructions"]
            self.cycles += got["cycles"]
        return r

    def figures(self, prefix: str) -> dict[str, float]:
        """``<prefix>_us`` per call and, when counted, ``<prefix>_instructions`` per call and
        ``<prefix>_ipc`` (instructions per cycle)."""
        out = {f"{prefix}_us": 1e6 * self.seconds / max(self.calls, 1)}
        if self.counted and self.cycles > 0:
            out[f"{prefix}_instructions"] = self.instructions / self.counted
            out[f"{prefix}_ipc"] = self.instructions / self.cycles
        return out


def ppo_env_share(total_steps: int, config: str = "train/ppo.yaml",
                  n_envs: int | None = None, replay_calls: int = 200) -> dict[str, float]:
    """Fraction of an SB3 PPO training run's wall time spent inside the env's step and reset.

    The run is built as ``washout-gym train`` builds it from ``config`` (members, policy,
    hyperparameters, reward normalisation), without evaluation and checkpoints; torch on one
    thread, as training sets it.

    Also the cost of one env step (``step_wait``, all members) in PPO's loop, ``env_step_us``,
    beside the same env stepping ``replay_calls`` times back to back with the last actions PPO
    sent (:data:`POOL` of them, cycled), ``env_step_back_to_back_us``: the same work, but with
    the caches holding the env's code and data instead of what PPO's policy and update left
    there. Where the hardware counters are granted, each with the calling thread's
    instructions and instructions per cycle (``_instructions``, ``_ipc``; the main thread
    only: a worker thread's share of a parallel step is not counted)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv
    from washout_gym.train.diagnostics.counters import open_counters
    from washout_gym.train.learning.training import policy_kwargs, read_train_config

    cfg = read_train_config(config)
    if cfg.algo != "ppo":
        raise ValueError(f"{config}: the env-share benchmark needs a PPO config, got "
                         f"{cfg.algo!r}")
    n = cfg.n_envs if n_envs is None else n_envs
    torch.set_num_threads(1)
    inner = WashoutSB3VecEnv(n, cfg.env.build())
    inner.seed(cfg.seed)
    spent = [0.0]
    counters = open_counters()
    in_loop = _StepTally(counters)
    sent: list[np.ndarray] = []
    step_async, step_wait, reset = inner.step_async, inner.step_wait, inner.reset

    def keep(actions: np.ndarray) -> None:
        sent.append(np.array(actions, copy=True))
        del sent[:-POOL]
        step_async(actions)

    def timed_step() -> Any:
        r = in_loop.time(step_wait)
        spent[0] += in_loop.last              # the step alone, not the counters' reads
        return r

    def timed_reset() -> Any:
        t0 = time.perf_counter()
        r = reset()
        spent[0] += time.perf_counter() - t0
        return r

    inner.step_async = keep  # type: ignore[method-assign]
    inner.step_wait = timed_step  # type: ignore[method-assign]
    inner.reset = timed_reset  # type: ignore[method-assign]
    venv: Any = VecMonitor(inner)
    if cfg.normalize_reward:
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True,
                            gamma=float(cfg.hyperparameters.get("gamma", 0.99)))
    model = PPO("MlpPolicy", venv, seed=cfg.seed, device="cpu", verbose=0,
                policy_kwargs=policy_kwargs(cfg.policy) or None, **cfg.hyperparameters)
    try:
        t0 = time.perf_counter()
        model.learn(total_timesteps=total_steps)
        wall = time.perf_counter() - t0
        back_to_back = _StepTally(counters)
        for i in range(replay_calls if sent else 0):
            step_async(sent[i % len(sent)])
            back_to_back.time(step_wait)
    finally:
        if counters is not None:
            counters.close()
    return {"timesteps": float(total_steps), "n_envs": float(n), "wall_s": wall,
            "env_s": spent[0], "env_share": spent[0] / wall,
            "timesteps_per_s": total_steps / wall, "env_steps": float(in_loop.calls),
            **in_loop.figures("env_step"), **back_to_back.figures("env_step_back_to_back")}


BUSY_KEYS = {"single": ("washout_agent_steps_per_s", "cartpole_steps_per_s", "ratio"),
             "vector": ("washout_agent_steps_per_s", "cartpole_vector_steps_per_s", "ratio",
                        "per_member_us", "parallel_fraction", "vs_one_thread",
                        "compiled_vs_one_thread", "compiled_share")}
"""The figures a ``busy`` run adds (as ``busy_<key>``) to the single-env and vector rows."""


def construction_seconds(num_envs: int = 256) -> dict[str, float]:
    """Wall time [s] of building a native vector env of ``num_envs`` members of the default
    config: ``cold`` with the process's memos emptied first (the scenarios' samples,
    :mod:`~washout_gym.envs.scenarios.memo`, and the parsed configs: every synthetic scenario
    generated, every JSBSim flight read from the scenario cache, all resampled), then
    ``warm``, the same construction again; with ``num_envs``."""
    from washout_gym.envs.scenarios import memo
    from washout_gym.envs.util.reading import forget_parsed
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    memo.SAMPLES.clear()
    forget_parsed()
    out: dict[str, float] = {"num_envs": num_envs}
    for kind in ("cold", "warm"):
        t0 = time.perf_counter()
        WashoutTuningVectorEnv(num_envs=num_envs)
        out[kind] = time.perf_counter() - t0
    return out


def bench_env(batches: list[int], threads: list[int], seconds: float, ppo_steps: int,
              actions: str = "random", ppo_config: str = "train/ppo.yaml",
              ppo_envs: int | None = None, repeats: int = 2, busy: int = 0,
              population: tuple[int, int] | None = None) -> dict[str, Any]:
    """The env benchmarks of the module docstring, as one JSON-ready mapping: ``single``,
    ``vector`` (one row per size and thread count; ``threads`` 0 is the default,
    ``sim.threads: 0``) and, unless ``ppo_steps`` is 0, ``ppo``. With ``busy`` > 0 the single
    and vector measurements are repeated beside that many busy processes
    (:class:`BusyProcesses`, ended before this returns): each row gains ``busy_<key>`` for
    the keys of :data:`BUSY_KEYS`, and the mapping ``busy`` (the count) and
    ``busy_cores_free``. ``population`` ``(K, S)``: also ``population``
    (:func:`bench_population`). ``parallel_region_us``: :func:`parallel_region_us`.
    ``construction_s``: :func:`construction_seconds`."""
    out: dict[str, Any] = {"single": bench_single(seconds, actions, repeats),
                           "vector": bench_vector(batches, threads, seconds, actions, repeats),
                           "cores_free": cores_free(max(threads) or max_threads()),
                           "parallel_region_us": parallel_region_us(),
                           "construction_s": construction_seconds()}
    if busy > 0:
        with BusyProcesses(busy):
            single = bench_single(seconds, actions, repeats)
            vector = bench_vector(batches, threads, seconds, actions, repeats)
            free = cores_free(max(threads) or max_threads())
        for k in BUSY_KEYS["single"]:
            out["single"][f"busy_{k}"] = single[k]
        for row, b_row in zip(out["vector"], vector):
            for k in BUSY_KEYS["vector"]:
                if k in b_row:                # vs_one_thread: with 1 among the threads
                    row[f"busy_{k}"] = b_row[k]
        out["busy"], out["busy_cores_free"] = busy, free
    if population is not None:
        out["population"] = bench_population(population[0], population[1], seconds,
                                             repeats=repeats)
    if ppo_steps > 0:
        out["ppo"] = ppo_env_share(ppo_steps, ppo_config, ppo_envs)
    return out
