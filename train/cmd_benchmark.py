"""``washout-gym benchmark core|env|all``: throughput, printed beside Gymnasium's CartPole
measured in the same process (so the ratio, not the absolute number, is what travels between
machines).

- ``core``: full-chain sim steps per second (washout + limiter + base + cues + perception +
  fidelity metrics) at batch sizes 1, 16, 256, 4096, beside ``CartPoleVectorEnv`` steps/s.
- ``env``: agent steps per second of the single env through ``gymnasium.make`` and of the
  native vector env at N = 1, 16, 256, beside ``CartPole-v1`` and ``CartPoleVectorEnv``; and
  the env's share of an SB3 PPO training step.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=["core", "env", "all"], help="what to measure")
    p.add_argument("--batches", type=int, nargs="+", default=None,
                   help="batch sizes (core: 1 16 256 4096; env: 1 16 256)")
    p.add_argument("--seconds", type=float, default=1.5,
                   help="minimum wall time per measurement [s] (default 1.5)")
    p.add_argument("--ppo-steps", type=int, default=32768,
                   help="PPO timesteps for the env-share measurement (0 to skip)")
    p.add_argument("--ppo-envs", type=int, default=64,
                   help="members of the native batch PPO trains on (default 64, as the "
                        "shipped train configs)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _rate(fn: Callable[[int], int], seconds: float) -> float:
    """Items per second of ``fn(n) -> items`` over at least ``seconds``."""
    fn(2)  # warm up
    n, elapsed, items = 4, 0.0, 0
    while elapsed < seconds:
        t0 = time.perf_counter()
        items = fn(n)
        elapsed = time.perf_counter() - t0
        if elapsed < seconds:
            n *= 2
    return items / elapsed


def bench_core(batches: list[int], seconds: float) -> list[dict[str, Any]]:
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    from washout_gym.envs.config import SimConfig, load_washout
    from washout_gym.envs.physics.core import MotionCueingCore
    from washout_gym.envs.physics.metrics import FidelityAccumulator

    sim = SimConfig()
    params = load_washout()
    rows = []
    for B in batches:
        core = MotionCueingCore(B, sim, params)
        acc = FidelityAccumulator(B, core.thresholds)
        rng = np.random.default_rng(0)
        T = 512
        t = np.arange(T) * sim.dt
        phase = rng.uniform(0, 2 * np.pi, (B, 6))
        # moderate manoeuvring on every axis at once (0.05 g, 3 deg/s): the limiter and the
        # guard act now and then, as in flown scenarios
        f = 0.5 * np.sin(1.3 * t[:, None, None] + phase[None, :, :3])
        f[..., 2] -= sim.g
        w = 0.05 * np.sin(0.9 * t[:, None, None] + phase[None, :, 3:])
        guard = [0, 0]

        def run_core(n: int) -> int:
            for k in range(n):
                s = core.step(f[k % T], w[k % T])
                b = s.base
                acc.update(s.perceived_ac, s.perceived_sim, b.envelope_hit, b.guard,
                           b.violation, b.margins.min(axis=1))
                guard[0] += int(b.guard.sum())
                guard[1] += B
            return n * B

        cart = CartPoleVectorEnv(num_envs=B)
        cart.reset(seed=0)
        acts = rng.integers(0, 2, (64, B))

        def run_cart(n: int) -> int:
            for k in range(n):
                cart.step(acts[k % 64])
            return n * B

        r_core = _rate(run_core, seconds)
        r_cart = _rate(run_cart, seconds)
        rows.append({"batch": B, "core_sim_steps_per_s": r_core,
                     "cartpole_vector_steps_per_s": r_cart, "ratio": r_core / r_cart,
                     "guard_fraction": guard[0] / max(guard[1], 1)})
    return rows


def bench_env(batches: list[int], seconds: float, ppo_steps: int,
              ppo_envs: int = 64) -> dict[str, Any]:
    import gymnasium as gym
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    import washout_gym.envs  # noqa: F401 - registers the ids
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    out: dict[str, Any] = {}

    def single_rate(env_id: str) -> float:
        env = gym.make(env_id)
        env.reset(seed=0)
        a = env.action_space.sample()

        def run(n: int) -> int:
            for _ in range(n):
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    env.reset()
            return n

        r = _rate(run, seconds)
        env.close()
        return r

    out["single"] = {"washout_agent_steps_per_s": single_rate("washout_gym.envs:SPMSWashout-v0"),
                     "cartpole_steps_per_s": single_rate("CartPole-v1")}
    out["single"]["ratio"] = (out["single"]["washout_agent_steps_per_s"]
                              / out["single"]["cartpole_steps_per_s"])
    rows = []
    for N in batches:
        venv = WashoutTuningVectorEnv(num_envs=N)
        venv.reset(seed=0)
        acts = np.zeros((N, venv.single_action_space.shape[0]), dtype=np.float32)

        def run_v(n: int) -> int:
            for _ in range(n):
                venv.step(acts)
            return n * N

        cart = CartPoleVectorEnv(num_envs=N)
        cart.reset(seed=0)
        cacts = np.zeros(N, dtype=np.int64)

        def run_c(n: int) -> int:
            for _ in range(n):
                cart.step(cacts)
            return n * N

        rv, rc = _rate(run_v, seconds), _rate(run_c, seconds)
        rows.append({"num_envs": N, "washout_agent_steps_per_s": rv,
                     "cartpole_vector_steps_per_s": rc, "ratio": rv / rc})
    out["vector"] = rows
    if ppo_steps > 0:
        out["ppo"] = ppo_env_share(ppo_steps, ppo_envs)
    return out


def ppo_env_share(total_steps: int, n_envs: int = 64) -> dict[str, float]:
    """Fraction of an SB3 PPO training run's wall time spent inside the env's step/reset."""
    import torch
    from stable_baselines3 import PPO

    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    torch.set_num_threads(1)
    venv = WashoutSB3VecEnv(n_envs)
    spent = [0.0]
    inner_step, inner_reset = venv.step_wait, venv.reset

    def timed_step():  # noqa: ANN202
        t0 = time.perf_counter()
        r = inner_step()
        spent[0] += time.perf_counter() - t0
        return r

    def timed_reset():  # noqa: ANN202
        t0 = time.perf_counter()
        r = inner_reset()
        spent[0] += time.perf_counter() - t0
        return r

    venv.step_wait = timed_step  # type: ignore[method-assign]
    venv.reset = timed_reset  # type: ignore[method-assign]
    # the hyperparameters of configs/train/ppo.yaml (64 steps per member per rollout,
    # 2 x 128 networks, batch 512, 5 epochs)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=512, n_epochs=5, seed=0,
                device="cpu", verbose=0,
                policy_kwargs={"net_arch": {"pi": [128, 128], "vf": [128, 128]},
                               "log_std_init": -1.0})
    t0 = time.perf_counter()
    model.learn(total_timesteps=total_steps)
    wall = time.perf_counter() - t0
    return {"timesteps": float(total_steps), "n_envs": float(n_envs), "wall_s": wall,
            "env_s": spent[0], "env_share": spent[0] / wall,
            "timesteps_per_s": total_steps / wall}


def run(args: argparse.Namespace) -> int:
    result: dict[str, Any] = {}
    if args.what in ("core", "all"):
        result["core"] = bench_core(args.batches or [1, 16, 256, 4096], args.seconds)
    if args.what in ("env", "all"):
        result["env"] = bench_env(args.batches or [1, 16, 256], args.seconds, args.ppo_steps,
                                  args.ppo_envs)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    if "core" in result:
        print("physics core: full-chain sim steps/s (washout+limiter+base+perception+metrics)")
        print(f"{'batch':>6} {'washout-gym':>14} {'CartPoleVectorEnv':>18} {'ratio':>8} "
              f"{'guard steps':>12}")
        for r in result["core"]:
            print(f"{r['batch']:>6} {r['core_sim_steps_per_s']:>14,.0f} "
                  f"{r['cartpole_vector_steps_per_s']:>18,.0f} {r['ratio']:>8.3f} "
                  f"{100 * r['guard_fraction']:>11.1f}%")
    if "env" in result:
        e = result["env"]
        s = e["single"]
        print("environment: agent steps/s (one agent step = "
              "decision_interval/dt sim steps, 10 by default)")
        print(f"  single env via gym.make: {s['washout_agent_steps_per_s']:,.0f}   "
              f"CartPole-v1: {s['cartpole_steps_per_s']:,.0f}   ratio {s['ratio']:.4f}")
        print(f"{'N':>6} {'washout-gym vector':>19} {'CartPoleVectorEnv':>18} {'ratio':>8}")
        for r in e["vector"]:
            print(f"{r['num_envs']:>6} {r['washout_agent_steps_per_s']:>19,.0f} "
                  f"{r['cartpole_vector_steps_per_s']:>18,.0f} {r['ratio']:>8.4f}")
        if "ppo" in e:
            p = e["ppo"]
            print(f"  SB3 PPO ({int(p['timesteps'])} steps, {int(p['n_envs'])} envs, native "
                  f"batch): {p['timesteps_per_s']:,.0f} steps/s, env share "
                  f"{100 * p['env_share']:.1f} % of wall time")
    return 0
