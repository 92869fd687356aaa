r"""PPO in one file, CleanRL style, on a washout-gym id through Gymnasium's vector API only.

Reads top to bottom: arguments (one dataclass, also the logged config), the env factory with
the usual wrapper chain, the agent, the rollout / GAE / update loop. It uses nothing of
washout-gym but the registered id, so it is also a template for any Gymnasium-only trainer::

    python -m washout_gym.train.learning.cleanrl_ppo --total-timesteps 20000 --num-envs 4
    python -m washout_gym.train.learning.cleanrl_ppo --scenarios steps-surge-s0 pulses-roll-s0 \
        --max-episode-steps 32 --total-timesteps 4096 --output runs/cleanrl

Vectorisation: ``gym.vector.SyncVectorEnv`` with ``AutoresetMode.SAME_STEP`` over single envs
made by ``gym.make`` (the native ``vector_entry_point`` env is NEXT_STEP; this script shows the
other contract). With SAME_STEP the observation returned at an episode's end is already the
next episode's first one; the last one is in ``info["final_obs"]``. Unlike the classic CleanRL
script, a *truncated* episode (the scenario's end, not a failure) is bootstrapped from the
value of that final observation, since the scenario ending says nothing about the state.

Wrapper chain per env (as CleanRL's continuous PPO): RecordEpisodeStatistics, ClipAction,
NormalizeObservation, TransformObservation (clip to ±10), NormalizeReward, TransformReward
(clip to ±10). The env's observation is already normalised; the running normaliser is kept
because it is what users of such scripts expect.

Outputs (``--output DIR``): ``config.json`` (the arguments), ``agent.pt`` (state dict) and
``progress.csv`` (one row per iteration), each written atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from torch.distributions.normal import Normal


@dataclass
class Args:
    """Arguments of the run (each is a ``--kebab-case`` option)."""

    env_id: str = "washout_gym.envs:SPMSWashout-v0"
    """a registered Gymnasium id (``module:Name-v0`` imports the package itself)"""
    scenarios: list[str] = field(default_factory=list)
    """scenario names (default: the env config's training split)"""
    max_episode_steps: int = 0
    """horizon cap in agent steps (a TimeLimit; 0: the scenario's end)"""
    seed: int = 0
    """seed of torch, numpy and the envs"""
    total_timesteps: int = 20000
    """env steps over all envs"""
    num_envs: int = 4
    """envs in the SyncVectorEnv"""
    num_steps: int = 128
    """steps per env per rollout"""
    learning_rate: float = 3e-4
    anneal_lr: bool = True
    gamma: float = 0.98
    gae_lambda: float = 0.95
    num_minibatches: int = 4
    update_epochs: int = 4
    clip_coef: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: float = 0.0
    """stop an update early above this approximate KL (0: never)"""
    log_std_init: float = -1.0
    """initial log std of the Gaussian policy (std 0.37 around the reference drive a = 0)"""
    hidden: int = 64
    """width of the two hidden layers"""
    torch_threads: int = 1
    output: str = ""
    """run folder for config.json, agent.pt, progress.csv (empty: write nothing)"""
    quiet: bool = False


def parse_args(argv: Sequence[str] | None = None) -> Args:
    """An argparse parser generated from :class:`Args` (no extra dependency)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    for f in dataclasses.fields(Args):
        opt = "--" + f.name.replace("_", "-")
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        else:
            default = f.default_factory()  # type: ignore[operator]
        if f.type in ("bool", bool):
            p.add_argument(opt, action=argparse.BooleanOptionalAction, default=default)
        elif f.name == "scenarios":
            p.add_argument(opt, nargs="+", default=default)
        else:
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            p.add_argument(opt, type=kind, default=default)
    return Args(**vars(p.parse_args(argv)))


def make_env(args: Args, idx: int) -> Callable[[], gym.Env]:
    """A thunk building env ``idx`` with the usual wrapper chain."""

    def thunk() -> gym.Env:
        kwargs: dict[str, Any] = {}
        if args.scenarios:
            kwargs["scenarios"] = {"names": list(args.scenarios)}
        # gym.make's own max_episode_steps: a TimeLimit, as for any Gymnasium id
        env = gym.make(args.env_id, max_episode_steps=args.max_episode_steps or None, **kwargs)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        env = gym.wrappers.NormalizeObservation(env)
        env = gym.wrappers.TransformObservation(env, lambda o: np.clip(o, -10, 10),
                                                env.observation_space)
        env = gym.wrappers.NormalizeReward(env, gamma=args.gamma)
        env = gym.wrappers.TransformReward(env, lambda r: min(max(float(r), -10.0), 10.0))
        env.action_space.seed(args.seed + idx)
        return env

    return thunk


def layer(m: nn.Linear, std: float = float(np.sqrt(2)), bias: float = 0.0) -> nn.Linear:
    """Orthogonal init, as in the PPO implementation details."""
    nn.init.orthogonal_(m.weight, std)
    nn.init.constant_(m.bias, bias)
    return m


class Agent(nn.Module):
    """Separate actor and critic MLPs; a state-independent log std."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, log_std_init: float) -> None:
        super().__init__()
        self.critic = nn.Sequential(layer(nn.Linear(obs_dim, hidden)), nn.Tanh(),
                                    layer(nn.Linear(hidden, hidden)), nn.Tanh(),
                                    layer(nn.Linear(hidden, 1), std=1.0))
        self.actor_mean = nn.Sequential(layer(nn.Linear(obs_dim, hidden)), nn.Tanh(),
                                        layer(nn.Linear(hidden, hidden)), nn.Tanh(),
                                        layer(nn.Linear(hidden, act_dim), std=0.01))
        self.actor_logstd = nn.Parameter(torch.full((1, act_dim), float(log_std_init)))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        """The critic's value estimate ``(B, 1)`` of observations ``x`` ``(B, obs_dim)``."""
        return self.critic(x)

    def get_action_and_value(self, x: torch.Tensor, action: torch.Tensor | None = None
                             ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(action, log_prob, entropy, value)`` at observations ``x`` ``(B, obs_dim)``: the
        action sampled from the diagonal Gaussian policy unless given, its log-probability and the
        policy's entropy summed over the action dimensions ``(B,)``, and the critic's value
        ``(B, 1)``."""
        mean = self.actor_mean(x)
        dist = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


def _atomic_write(path: Path, write: Callable[[Path], Any]) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o644)  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def train(args: Args) -> dict[str, Any]:
    """Run PPO; returns a summary (steps, seconds, mean returns of the first and last
    iterations, the per-iteration rows)."""
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    torch.set_num_threads(args.torch_threads)
    batch_size = args.num_envs * args.num_steps
    minibatch_size = batch_size // args.num_minibatches
    iterations = max(1, args.total_timesteps // batch_size)
    out = Path(args.output) if args.output else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _atomic_write(out / "config.json", lambda p: p.write_text(
            json.dumps(dataclasses.asdict(args), indent=2) + "\n", encoding="utf-8"))

    envs = gym.vector.SyncVectorEnv([make_env(args, i) for i in range(args.num_envs)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    assert isinstance(envs.single_action_space, gym.spaces.Box)
    obs_shape = envs.single_observation_space.shape
    assert obs_shape is not None
    obs_dim = int(np.prod(obs_shape))
    act_dim = int(np.prod(envs.single_action_space.shape))
    agent = Agent(obs_dim, act_dim, args.hidden, args.log_std_init)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    obs = torch.zeros((args.num_steps, args.num_envs, obs_dim))
    actions = torch.zeros((args.num_steps, args.num_envs, act_dim))
    logprobs = torch.zeros((args.num_steps, args.num_envs))
    rewards = torch.zeros((args.num_steps, args.num_envs))
    dones = torch.zeros((args.num_steps, args.num_envs))
    values = torch.zeros((args.num_steps, args.num_envs))

    global_step = 0
    t0 = time.perf_counter()
    next_obs_np, _ = envs.reset(seed=args.seed)
    next_obs = torch.as_tensor(next_obs_np, dtype=torch.float32)
    next_done = torch.zeros(args.num_envs)
    rows: list[dict[str, float]] = []
    for iteration in range(1, iterations + 1):
        if args.anneal_lr:
            optimizer.param_groups[0]["lr"] = \
                (1.0 - (iteration - 1.0) / iterations) * args.learning_rate
        ep_returns: list[float] = []
        step_errors: list[float] = []
        for step in range(args.num_steps):
            global_step += args.num_envs
            obs[step] = next_obs
            dones[step] = next_done
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
            values[step] = value.flatten()
            actions[step] = action
            logprobs[step] = logprob
            next_obs_np, reward, term, trunc, info = envs.step(action.numpy())
            reward = np.asarray(reward, dtype=np.float64)
            if "final_obs" in info:
                _episode_ends(args, agent, info, term, trunc, reward, ep_returns, step_errors)
            if "perceived_error_rms" in info:  # the washout env's own fidelity term
                mask = info["_perceived_error_rms"]
                step_errors += [float(e) for e in info["perceived_error_rms"][mask]]
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32)
            next_obs = torch.as_tensor(next_obs_np, dtype=torch.float32)
            next_done = torch.as_tensor(np.logical_or(term, trunc), dtype=torch.float32)

        advantages, returns = _advantages(args, agent, next_obs, next_done, rewards, dones,
                                          values)

        b_obs = obs.reshape((-1, obs_dim))
        b_logprobs = logprobs.reshape(-1)
        b_actions = actions.reshape((-1, act_dim))
        b_advantages = advantages.reshape(-1)
        b_returns = returns.reshape(-1)
        b_values = values.reshape(-1)
        b_inds = np.arange(batch_size)
        clipfracs: list[float] = []
        approx_kl = torch.zeros(())
        for _ in range(args.update_epochs):
            rng.shuffle(b_inds)
            for start in range(0, batch_size, minibatch_size):
                mb = b_inds[start:start + minibatch_size]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                    b_obs[mb], b_actions[mb])
                logratio = newlogprob - b_logprobs[mb]
                ratio = logratio.exp()
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - logratio).mean()
                    clipfracs.append(float(((ratio - 1.0).abs() > args.clip_coef)
                                           .float().mean()))
                mb_adv = b_advantages[mb]
                mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(-mb_adv * ratio, -mb_adv * torch.clamp(
                    ratio, 1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((newvalue.view(-1) - b_returns[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + v_loss * args.vf_coef
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
            if args.target_kl and approx_kl > args.target_kl:
                break

        y_pred, y_true = b_values.numpy(), b_returns.numpy()
        var_y = np.var(y_true)
        row = {"iteration": iteration, "global_step": global_step,
               "sps": round(global_step / (time.perf_counter() - t0), 1),
               "episodes": len(ep_returns),
               "mean_return": float(np.mean(ep_returns)) if ep_returns else float("nan"),
               "perceived_error_rms": float(np.mean(step_errors)) if step_errors
               else float("nan"),
               "value_loss": float(v_loss.detach()), "policy_loss": float(pg_loss.detach()),
               "approx_kl": float(approx_kl), "clipfrac": float(np.mean(clipfracs)),
               "explained_variance": float("nan") if var_y == 0
               else float(1 - np.var(y_true - y_pred) / var_y)}
        rows.append(row)
        if not args.quiet:
            print(f"iter {iteration}/{iterations} step {global_step} sps {row['sps']:.0f} "
                  f"episodes {row['episodes']} return {row['mean_return']:.4g} "
                  f"err {row['perceived_error_rms']:.4g} kl {row['approx_kl']:.3g}",
                  flush=True)
        if out is not None:
            _write_progress(out / "progress.csv", rows)
            _atomic_write(out / "agent.pt", lambda p: torch.save(agent.state_dict(), p))
    envs.close()
    finite = [r["mean_return"] for r in rows if np.isfinite(r["mean_return"])]
    return {"global_step": global_step, "seconds": time.perf_counter() - t0,
            "first_mean_return": finite[0] if finite else float("nan"),
            "last_mean_return": finite[-1] if finite else float("nan"), "rows": rows,
            "agent": agent}


def _episode_ends(args: Args, agent: Agent, info: dict[str, Any], term: np.ndarray,
                  trunc: np.ndarray, reward: np.ndarray, ep_returns: list[float],
                  step_errors: list[float]) -> None:
    """Handle the episodes that ended in this step (SAME_STEP autoreset: their last
    observations are in ``info["final_obs"]``): add to ``reward`` (in place) of each truncated,
    not terminated one gamma times the value of its final observation, and append the
    finished episodes' returns to ``ep_returns`` and their perceived-error RMS to
    ``step_errors``."""
    ended = np.flatnonzero(info["_final_obs"])
    final = info["final_info"]
    # truncated (not terminated) episodes: bootstrap from the final state's value
    cut = [i for i in ended if trunc[i] and not term[i]]
    if cut:
        fo = torch.as_tensor(np.stack([info["final_obs"][i] for i in cut]),
                             dtype=torch.float32)
        with torch.no_grad():
            reward[cut] += args.gamma * agent.get_value(fo).flatten().numpy()
    if "episode" in final:
        for i in np.flatnonzero(final["_episode"]):
            ep_returns.append(float(final["episode"]["r"][i]))
    if "perceived_error_rms" in final:
        err = final["perceived_error_rms"]
        step_errors += [float(err[i]) for i in ended]


def _advantages(args: Args, agent: Agent, next_obs: torch.Tensor, next_done: torch.Tensor,
                rewards: torch.Tensor, dones: torch.Tensor, values: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimation over the rollout (``(num_steps, num_envs)`` tensors;
    the episode boundaries cut the recursion): ``(advantages, returns)``."""
    with torch.no_grad():
        next_value = agent.get_value(next_obs).reshape(1, -1)
        advantages = torch.zeros_like(rewards)
        lastgaelam = torch.zeros(args.num_envs)
        for t in reversed(range(args.num_steps)):
            if t == args.num_steps - 1:
                nextnonterminal, nextvalues = 1.0 - next_done, next_value
            else:
                nextnonterminal, nextvalues = 1.0 - dones[t + 1], values[t + 1]
            delta = rewards[t] + args.gamma * nextvalues * nextnonterminal - values[t]
            lastgaelam = delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
            advantages[t] = lastgaelam
        returns = advantages + values
    return advantages, returns


def _write_progress(path: Path, rows: list[dict[str, float]]) -> None:
    keys = list(rows[0])
    text = ",".join(keys) + "\n" + "".join(
        ",".join(repr(r[k]) for k in keys) + "\n" for r in rows)
    _atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry: train with the parsed arguments and print the steps, time and the
    first and last iterations' mean episode return; exit status 0."""
    summary = train(parse_args(argv))
    print(f"done: {summary['global_step']} steps in {summary['seconds']:.1f} s; mean episode "
          f"return {summary['first_mean_return']:.4g} (first iteration) -> "
          f"{summary['last_mean_return']:.4g} (last)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
