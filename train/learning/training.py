"""Training SB3 agents (PPO, SAC, TD3, sb3-contrib's RecurrentPPO) on the native vector env
through the SB3 adapter.

A training config (``configs/train/*.yaml``) is typed data in the spirit of RL Zoo, but
validated: an unknown hyperparameter is an error listing the allowed ones; the network
architecture and activation are data, never code strings::

    algo: ppo                      # ppo | sac | td3 | recurrent_ppo
    seed: 0
    total_timesteps: 200000        # env steps (agent decisions), all members together:
                                   # PPO at least one rollout (n_steps x n_envs), SAC / TD3
                                   # more than learning_starts; rounded up to whole
                                   # rollouts (rounds of train_freq x n_envs), said so
    n_envs: 8                      # members of the native batch
    env: {config: env/spms.yaml, overrides: {}}   # paths relative to this file
    policy: {net_arch: [64, 64], activation: tanh, log_std_init: -1.0}
    hyperparameters: {learning_rate: 3.0e-4, n_steps: 256, ...}
    normalize_reward: true         # VecNormalize on the reward only (observations are
                                   # already normalised by the env)
    evaluation: {split: validation, every_steps: 20000, max_scenarios: 0,
                 score: return,       # return | headline: what selects best.zip
                 at_start: false}     # true: also validate the untrained policy (step 0)
    checkpoint_every_steps: 20000
    output: runs/train/ppo         # relative to the working directory

The run folder holds ``config.yaml`` (the resolved config, its input paths relative to the run
folder: ``washout-gym train --config RUN/config.yaml`` reproduces the run), ``env.json`` (the
env spec with the SHA-256 of every file it names), ``last.zip`` / ``best.zip`` (each one atomic
file: the model, its VecNormalize statistics as arrays and, for ``last`` of SAC / TD3, the
replay buffer; :mod:`washout_gym.agents.checkpoint`), ``state.json`` (step count, best
validation score), ``eval.csv`` (validation history) and ``tb/`` (TensorBoard).

Ctrl-C (SIGINT) or SIGTERM during a run does not raise an exception at whatever point the
program happens to be (inside the compiled physics, a save, an optimiser step): the signal sets
a flag, training stops at the next env step, ``last.zip`` is saved and the run reports itself
interrupted. A second Ctrl-C aborts at once. One run at a time per run folder (a lock);
temporary files left by a killed run are removed when the next one starts. A new run into a
folder that holds one is refused unless it is resumed (``--resume``) or replaced
(``--overwrite``), and even then the config is validated and the env and model built before
anything is removed.

Held-out protection: the env's scenario pool and the validation split are checked when the
config is read and again when the run starts
(:func:`~washout_gym.train.common.run_config.check_not_heldout`).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.agents.algorithms import ALGORITHMS, POLICY_ALIASES, algorithm_class
from washout_gym.agents.checkpoint import (
    NormalizationStats,
    activation_class,
    legacy_stats,
    load_model,
    load_replay_buffer,
    read_checkpoint,
    save_checkpoint,
)
from washout_gym.agents.provenance import portable_env_spec
from washout_gym.agents.sb3 import SB3Agent, check_resumed_run_env, write_run_env
from washout_gym.envs.config import Reader, load_yaml
from washout_gym.envs.config.paths import recorded_path
from washout_gym.envs.util.errors import CheckpointError, ConfigError
from washout_gym.envs.util.io import (
    atomic_write_csv,
    atomic_write_json,
    atomic_write_yaml,
    folder_in_use,
    remove_stale_temps,
)
from washout_gym.envs.util.reading import read_json
from washout_gym.envs.util.text import show
from washout_gym.train.common.headline import macro_log_ratio
from washout_gym.train.common.output_folder import OUTPUT_KINDS, check_output_folder
from washout_gym.train.common.run_config import (
    TRAINING_SPLITS,
    EnvSpec,
    check_not_heldout,
    read_env_spec,
    with_reference,
)

# (kind, low, high): kind in float | int | bool | float_or_auto
_COMMON: dict[str, tuple[str, float, float]] = {
    "learning_rate": ("float", 0.0, 1.0),
    "gamma": ("float", 0.0, 1.0),
    "batch_size": ("int", 1, 1e7),
}
_OFF_POLICY: dict[str, tuple[str, float, float]] = {
    "buffer_size": ("int", 1, 1e8),
    "learning_starts": ("int", 0, 1e8),
    "tau": ("float", 0.0, 1.0),
    "train_freq": ("int", 1, 1e6),
    "gradient_steps": ("int", -1, 1e6),
}
_ON_POLICY: dict[str, tuple[str, float, float]] = {
    "n_steps": ("int", 1, 1e7), "n_epochs": ("int", 1, 1000),
    "gae_lambda": ("float", 0.0, 1.0), "clip_range": ("float", 0.0, 10.0),
    "ent_coef": ("float", 0.0, 10.0), "vf_coef": ("float", 0.0, 100.0),
    "max_grad_norm": ("float", 0.0, 1e6), "target_kl": ("float", 0.0, 10.0),
    "normalize_advantage": ("bool", 0, 1), "use_sde": ("bool", 0, 1),
    "sde_sample_freq": ("int", -1, 1e6)}
HYPERPARAMETERS: dict[str, dict[str, tuple[str, float, float]]] = {
    "ppo": {**_COMMON, **_ON_POLICY},
    "recurrent_ppo": {**_COMMON, **_ON_POLICY},
    "sac": {**_COMMON, **_OFF_POLICY, "ent_coef": ("float_or_auto", 0.0, 10.0),
            "target_update_interval": ("int", 1, 1e6),
            "target_entropy": ("float_or_auto", -1e3, 1e3), "use_sde": ("bool", 0, 1),
            "sde_sample_freq": ("int", -1, 1e6)},
    "td3": {**_COMMON, **_OFF_POLICY, "policy_delay": ("int", 1, 1000),
            "target_policy_noise": ("float", 0.0, 10.0),
            "target_noise_clip": ("float", 0.0, 10.0),
            "action_noise_sigma": ("float", 0.0, 10.0)},
}
"""SB3 hyperparameters a config may set, per algorithm, with their type and range.
``action_noise_sigma`` (TD3) builds a ``NormalActionNoise`` of that standard deviation."""

ACTIVATIONS: tuple[str, ...] = ("tanh", "relu", "elu", "leaky_relu", "silu")
POLICY_KEYS: dict[str, tuple[str, ...]] = {
    "ppo": ("net_arch", "activation", "log_std_init", "ortho_init"),
    "sac": ("net_arch", "activation", "log_std_init"),
    "td3": ("net_arch", "activation"),
    "recurrent_ppo": ("net_arch", "activation", "log_std_init", "ortho_init",
                      "lstm_hidden_size", "n_lstm_layers", "shared_lstm", "enable_critic_lstm"),
}


VALIDATION_SCORES: tuple[str, ...] = ("return", "headline")
"""What selects ``best.zip``: the mean validation episode return, or the evaluation's headline
on the validation scenarios (minus the macro mean over families of log(perceived-error RMS /
the reference drive's); higher is better)."""


@dataclass(frozen=True)
class EvalSettings:
    """Periodic validation: scenarios of ``split`` (train or validation, never heldout),
    every ``every_steps`` env steps, at most ``max_scenarios`` of them (0: all), scored by
    ``score`` (:data:`VALIDATION_SCORES`). ``at_start``: also validate before the first update
    (step 0), so ``best.zip`` can be the untrained policy: for a learner centred on a tuned
    vector (its mean action near a = 0 at the start), the selected checkpoint is then never
    worse on validation than the vector it started from."""

    split: str = "validation"
    every_steps: int = 20000
    max_scenarios: int = 0
    score: str = "return"
    at_start: bool = False


@dataclass(frozen=True)
class TrainConfig:
    """A training run (see the module docstring)."""

    algo: str
    seed: int
    total_timesteps: int
    n_envs: int
    env: EnvSpec
    policy: dict[str, Any]
    hyperparameters: dict[str, Any]
    normalize_reward: bool
    evaluation: EvalSettings
    checkpoint_every_steps: int
    output: str
    source: str = "<mapping>"
    given: str = ""
    """The config file as the caller named it (``--config``; "" for a mapping): what the
    run's ``config.yaml`` records when it lies outside the working directory
    (:func:`~washout_gym.envs.config.paths.recorded_path`)."""

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        """The config as data; ``relative_to``: the folder of the file it is written into
        (the env block's paths become relative to it)."""
        d: dict[str, Any] = {}
        for f in fields(self):
            if f.name in ("source", "given"):
                continue
            v = getattr(self, f.name)
            if f.name == "env":
                v = v.to_dict(relative_to)
            elif f.name == "evaluation":
                v = {g.name: getattr(v, g.name) for g in fields(v)}
            d[f.name] = v
        return d


def read_train_config(path: str | Path | dict[str, Any], tuned_reference: str | None = None,
                      *, reference: str | None = None, **overrides: Any) -> TrainConfig:
    """Read a train config file (or mapping) strictly; ``overrides`` replace top-level keys
    (None values ignored); ``reference`` sets ``env.overrides.reference`` (the washout
    parameter file a = 0 stands for, e.g. a tuner's ``washout.yaml``; ``train --reference``);
    ``tuned_reference``: the washout parameter file a config with
    ``env.reference_from_tuning: true`` acts around when it names none itself (see
    :func:`~washout_gym.train.common.run_config.read_env_spec`)."""
    if isinstance(path, dict):
        data, src, given = dict(path), "<train config mapping>", ""
    else:
        data, src = load_yaml(path)
        given = os.fspath(path)
    data.update({k: v for k, v in overrides.items() if v is not None})
    data = with_reference(data, reference)
    r = Reader(data, src)
    algo = r.choice("algo", ALGORITHMS)
    seed = r.int("seed", 0, 2**31 - 1, default=0)
    total = r.int("total_timesteps", 1, 10**10)
    n_envs = r.int("n_envs", 1, 4096, default=8)
    env = read_env_spec(r.sub("env"), "pkg:env/spms.yaml", tuned_reference)
    if env.build().static:
        raise r.error("env.config", env.config, "a dynamic (non-static) env config for "
                      "online tuning; the static variant is for `washout-gym tune`")
    policy = _read_policy(r.sub("policy"), algo) if r.has("policy") else {}
    hyper = _read_hyper(r.sub("hyperparameters"), algo) if r.has("hyperparameters") else {}
    norm = r.bool("normalize_reward", default=False)
    ev = EvalSettings()
    if r.has("evaluation"):
        er = r.sub("evaluation")
        ev = EvalSettings(er.choice("split", TRAINING_SPLITS, default="validation"),
                          er.int("every_steps", 1, 10**10, default=20000),
                          er.int("max_scenarios", 0, 10**6, default=0),
                          er.choice("score", VALIDATION_SCORES, default="return"),
                          er.bool("at_start", default=False))
        er.finish()
    ckpt = r.int("checkpoint_every_steps", 1, 10**10, default=20000)
    output = r.str("output")
    r.finish()
    _check_total(src, algo, total, n_envs, hyper)
    return TrainConfig(algo, seed, total, n_envs, env, policy, hyper, norm, ev, ckpt, output,
                       src, given)


_ALGO_NAMES = {"ppo": "PPO", "recurrent_ppo": "RecurrentPPO", "sac": "SAC", "td3": "TD3"}


def _sb3_default(algo: str, key: str) -> int:
    """SB3's default of the constructor argument ``key`` of ``algo`` (what a config without
    it gets)."""
    import inspect

    return int(inspect.signature(algorithm_class(algo)).parameters[key].default)


def _hyper_int(algo: str, hyper: dict[str, Any], key: str) -> int:
    return int(hyper[key]) if key in hyper else _sb3_default(algo, key)


def steps_per_round(algo: str, n_envs: int, hyper: dict[str, Any]) -> tuple[int, str]:
    """The env steps SB3 takes whole between two looks at ``total_timesteps``, and what they
    are: a PPO / RecurrentPPO rollout (``n_steps`` x ``n_envs``: it updates only on whole
    rollouts), a SAC / TD3 round of ``train_freq`` vector steps (``train_freq`` x
    ``n_envs``). A run's step count is always a whole number of these (:func:`steps_reached`)."""
    if algo in ("ppo", "recurrent_ppo"):
        n = _hyper_int(algo, hyper, "n_steps")
        return n * n_envs, (f"one {_ALGO_NAMES[algo]} rollout (hyperparameters.n_steps {n} x "
                            f"n_envs {n_envs})")
    f = _hyper_int(algo, hyper, "train_freq")
    return f * n_envs, (f"one {_ALGO_NAMES[algo]} round of vector steps "
                        f"(hyperparameters.train_freq {f} x n_envs {n_envs})")


def steps_reached(cfg: TrainConfig, start: int = 0) -> int:
    """The step count a run from step ``start`` (0, or a resumed checkpoint's) ends at when it
    is not interrupted: ``total_timesteps`` rounded up to whole rounds of
    :func:`steps_per_round` after ``start`` (``start`` itself when none remain)."""
    unit, _ = steps_per_round(cfg.algo, cfg.n_envs, cfg.hyperparameters)
    remaining = cfg.total_timesteps - start
    return start + (-(-remaining // unit) * unit if remaining > 0 else 0)


def _check_total(src: str, algo: str, total: int, n_envs: int, hyper: dict[str, Any]) -> None:
    """Refuse (:class:`ConfigError`) a ``total_timesteps`` that would train more than asked by
    whole multiples, or not at all: below one PPO / RecurrentPPO rollout (SB3 trains one whole
    rollout whatever the total: ``--total-timesteps 64`` trained 4,096 steps), or for SAC /
    TD3 not more than ``learning_starts`` (no update would ever be made)."""
    name = _ALGO_NAMES[algo]
    if algo in ("ppo", "recurrent_ppo"):
        unit, what = steps_per_round(algo, n_envs, hyper)
        if total < unit:
            raise ConfigError(
                f"{src}: key 'total_timesteps' (--total-timesteps): value {total} is not "
                f"allowed; expected at least {unit}, {what}: {name} updates its policy only "
                f"on whole rollouts, so a shorter run would train {unit} steps all the same. "
                f"Give {unit} or more, or a smaller n_steps or n_envs")
        return
    starts = _hyper_int(algo, hyper, "learning_starts")
    if total <= starts:
        raise ConfigError(
            f"{src}: key 'total_timesteps' (--total-timesteps): value {total} is not allowed; "
            f"expected more than hyperparameters.learning_starts ({starts}): {name} acts at "
            f"random and makes no update during its first {starts} steps, so a run of "
            f"{total} would never train. Give {starts + 1} or more, or a smaller "
            f"learning_starts")


def _read_policy(r: Reader, algo: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    allowed = POLICY_KEYS[algo]
    unknown = [k for k in r.keys() if k not in allowed]
    if unknown:
        raise ConfigError(f"{r.source}: unknown policy key(s) {unknown} for {algo}; allowed: "
                          f"{list(allowed)}")
    if r.has("net_arch"):
        na = r.raw("net_arch")
        ok_list = isinstance(na, list) and all(isinstance(x, int) and 0 < x <= 4096
                                               for x in na)
        heads = ("pi", "vf") if algo in ("ppo", "recurrent_ppo") else ("pi", "qf")
        ok_dict = isinstance(na, dict) and set(na) == set(heads) and all(
            isinstance(v, list) and all(isinstance(x, int) and 0 < x <= 4096 for x in v)
            for v in na.values())
        if not (ok_list or ok_dict):
            raise r.error("net_arch", na, f"a list of layer widths (e.g. [64, 64]) or a "
                          f"mapping with keys {list(heads)} of such lists")
        out["net_arch"] = na
    if r.has("activation"):
        out["activation"] = r.choice("activation", ACTIVATIONS)
    if r.has("log_std_init"):
        out["log_std_init"] = r.float("log_std_init", -10.0, 2.0)
    if r.has("ortho_init"):
        out["ortho_init"] = r.bool("ortho_init")
    if r.has("lstm_hidden_size"):     # recurrent_ppo: the LSTM's width and depth
        out["lstm_hidden_size"] = r.int("lstm_hidden_size", 1, 4096)
    if r.has("n_lstm_layers"):
        out["n_lstm_layers"] = r.int("n_lstm_layers", 1, 8)
    for k in ("shared_lstm", "enable_critic_lstm"):
        if r.has(k):
            out[k] = r.bool(k)
    if out.get("shared_lstm") and out.get("enable_critic_lstm", True):
        raise r.error("enable_critic_lstm", out.get("enable_critic_lstm", True),
                      "false when shared_lstm is true (the critic then uses the actor's LSTM)")
    r.finish()
    return out


def _read_hyper(r: Reader, algo: str) -> dict[str, Any]:
    table = HYPERPARAMETERS[algo]
    unknown = [k for k in r.keys() if k not in table]
    if unknown:
        raise ConfigError(f"{r.source}: unknown {algo.upper()} hyperparameter(s) "
                          f"{['hyperparameters.' + k for k in unknown]}; allowed: "
                          f"{sorted(table)}")
    out: dict[str, Any] = {}
    for k, (kind, lo, hi) in table.items():
        if not r.has(k):
            continue
        if kind == "float":
            out[k] = r.float(k, lo, hi)
        elif kind == "int":
            out[k] = r.int(k, int(lo), int(hi))
        elif kind == "bool":
            out[k] = r.bool(k)
        else:
            v = r.raw(k)
            if v == "auto":
                out[k] = "auto"
            else:
                out[k] = r.check_float(k, v, lo, hi)
    r.finish()
    return out


def policy_kwargs(policy: dict[str, Any]) -> dict[str, Any]:
    """SB3 ``policy_kwargs`` from the validated data (activation name -> torch class)."""
    out = dict(policy)
    if "activation" in out:
        out["activation_fn"] = activation_class(out.pop("activation"))
    return out


def _load_settings(cfg: TrainConfig, n_actions: int) -> dict[str, Any]:
    """Values of pickled SB3 fields the config knows (for a safe ``--resume`` load)."""
    kw = _sb3_kwargs(cfg, n_actions)
    out: dict[str, Any] = {k: kw[k] for k in ("train_freq", "action_noise", "clip_range")
                           if k in kw}
    if cfg.policy:
        out["policy_kwargs"] = policy_kwargs(cfg.policy)
    if cfg.algo in ("sac", "td3"):
        out.setdefault("train_freq", 1)
    return out


def _sb3_kwargs(cfg: TrainConfig, n_actions: int) -> dict[str, Any]:
    kw = dict(cfg.hyperparameters)
    if cfg.algo == "td3" and "action_noise_sigma" in kw:
        from stable_baselines3.common.noise import NormalActionNoise

        sigma = kw.pop("action_noise_sigma")
        kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), sigma * np.ones(n_actions))
    return kw


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------


@dataclass
class TrainResult:
    """What a run ended with: step count, best validation score and where it is."""

    run_dir: Path
    num_timesteps: int
    best_score: float
    best_step: int
    interrupted: bool
    seconds: float
    steps_per_second: float
    evaluations: list[dict[str, float]] = field(default_factory=list)


def _build_env(cfg: TrainConfig, stats: NormalizationStats | None) -> Any:
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    env_cfg = cfg.env.build()
    venv: Any = WashoutSB3VecEnv(cfg.n_envs, env_cfg)
    venv.seed(cfg.seed)
    venv = VecMonitor(venv)
    if cfg.normalize_reward:
        if stats is not None:
            venv = stats.wrap(venv, training=True)
        else:
            venv = VecNormalize(venv, norm_obs=False, norm_reward=True,
                                gamma=float(cfg.hyperparameters.get("gamma", 0.99)))
    return venv


class _Checkpointer:
    """Checkpoints of a model: one atomic zip with the VecNormalize statistics (and, for
    ``last`` off-policy, the replay buffer)."""

    def __init__(self, run_dir: Path, algo: str, venv: Any) -> None:
        self.run_dir = run_dir
        self.algo = algo
        self.venv = venv

    def save(self, model: Any, stem: str) -> Path:
        from stable_baselines3.common.vec_env import VecNormalize

        stats = NormalizationStats.of(self.venv) if isinstance(self.venv, VecNormalize) \
            else None
        return save_checkpoint(model, self.run_dir / f"{stem}.zip", stats,
                               replay_buffer=stem == "last" and self.algo in ("sac", "td3"))


class _StopRequest:
    """SIGINT / SIGTERM while a run is in progress set :attr:`signum` (the training loop
    stops at its next env step) instead of raising at an arbitrary point; a second one
    aborts with KeyboardInterrupt. Handlers are installed in the main thread only."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            self.restore()
            raise KeyboardInterrupt
        self.signum = signum

    @contextlib.contextmanager
    def installed(self) -> Iterator[_StopRequest]:
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._previous[s] = signal.signal(s, self._handle)
        try:
            yield self
        finally:
            self.restore()

    def restore(self) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)
        self._previous.clear()


def _validation_reference(cfg: TrainConfig, val_names: list[str]
                          ) -> tuple[dict[str, str], np.ndarray]:
    """The validation scenarios' families and the reference drive's perceived error on each
    (the headline score's denominator): the env's reference parameter set, without any action
    bank. Nothing (``{}``, an empty array) unless the score is the headline."""
    if cfg.evaluation.score != "headline":
        return {}, np.zeros(0)
    from washout_gym.agents.reference import ReferenceAgent
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.evaluation.evaluation import run_episodes

    val_cfg = cfg.env.build(scenarios={"names": val_names})
    lib = ScenarioLibrary.from_config(val_cfg.scenario_config)
    families = {n: lib.entry(n).family for n in val_names}
    ref_rows = run_episodes(ReferenceAgent(), cfg.env.build(
        scenarios={"names": val_names}, action_bank=None), val_names, seed=cfg.seed,
        families=families)
    return families, np.array([r.perceived_error_rms for r in ref_rows])


def _validates_at_start(cfg: TrainConfig, num_timesteps: int, state: dict[str, Any]) -> bool:
    """Whether a run starting at ``num_timesteps`` validates its untrained policy first: asked
    for (``evaluation.at_start``), a fresh run, nothing validated yet."""
    return cfg.evaluation.at_start and num_timesteps == 0 and not state.get("evaluations")


def _make_callback(cfg: TrainConfig, run_dir: Path, ckpt: _Checkpointer, state: dict[str, Any],
                   progress: bool, stop: _StopRequest) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    from washout_gym.envs.util.progress import Progress
    from washout_gym.train.evaluation.evaluation import run_episodes

    env_cfg = cfg.env.build()
    val_names = _validation_names(cfg)
    val_cfg = cfg.env.build(scenarios={"names": val_names})
    headline = cfg.evaluation.score == "headline"
    families, ref_err = _validation_reference(cfg, val_names)

    class WashoutCallback(BaseCallback):
        """Progress bar, episode fidelity logging, periodic validation (best.zip) and
        checkpoints (last.zip)."""

        def _on_training_start(self) -> None:
            # the steps the run really ends at (whole rounds): the bar never passes 100 %
            self.bar = Progress(steps_reached(cfg, self.num_timesteps), f"train {cfg.algo}",
                                "steps", initial=self.num_timesteps, enabled=progress)
            self.last_ckpt = self.num_timesteps
            self.last_eval = state.get("last_eval_step", 0)
            self.ep_err: list[float] = []
            if _validates_at_start(cfg, self.num_timesteps, state):
                self.evaluate()  # the untrained policy may be the best one (EvalSettings)

        def _on_step(self) -> bool:
            if stop.signum is not None:
                return False  # Ctrl-C / SIGTERM: stop here, between two env steps
            self.bar.update(self.training_env.num_envs)
            for info in self.locals.get("infos", []):
                em = info.get("episode_metrics")
                if em is not None:
                    self.ep_err.append(em["perceived_error_rms"])
                    self.logger.record_mean("rollout/ep_perceived_error_rms",
                                            em["perceived_error_rms"])
                    self.logger.record_mean("rollout/ep_guard_activations",
                                            em["guard_activations"])
            if self.num_timesteps - self.last_ckpt >= cfg.checkpoint_every_steps:
                self.checkpoint()
            if self.num_timesteps - self.last_eval >= cfg.evaluation.every_steps:
                self.evaluate()
            return True

        def evaluate(self) -> None:
            agent = SB3Agent(self.model, cfg.algo, action_names=tuple(
                p.name for p in env_cfg.action))
            rows = run_episodes(agent, val_cfg, val_names, seed=cfg.seed, families=families)
            err = float(np.mean([r["perceived_error_rms"] for r in rows]))
            mean_return = float(np.mean([r["episode_return"] for r in rows]))
            score = mean_return
            if headline:
                e = np.array([r["perceived_error_rms"] for r in rows])
                score = -float(macro_log_ratio(e, ref_err, [families[n] for n in val_names]))
            self.last_eval = self.num_timesteps
            self.logger.record("eval/mean_episode_return", mean_return)
            self.logger.record("eval/perceived_error_rms", err)
            self.logger.record("eval/score", score)
            rec = {"step": self.num_timesteps, "mean_episode_return": mean_return,
                   "score": score, "perceived_error_rms": err,
                   "guard_activations": float(np.mean([r["guard_activations"] for r in rows])),
                   "stroke_violations": float(np.sum([r["stroke_violations"] for r in rows]))}
            state.setdefault("evaluations", []).append(rec)
            if score > state.get("best_score", -math.inf):
                state["best_score"] = score
                state["best_step"] = self.num_timesteps
                ckpt.save(self.model, "best")
            state["last_eval_step"] = self.num_timesteps
            atomic_write_csv(run_dir / "eval.csv", state["evaluations"])
            self.bar.set_postfix(val_err=f"{err:.3g}", best=f"{state['best_score']:.4g}")
            self.write_state()

        def checkpoint(self) -> None:
            ckpt.save(self.model, "last")
            self.last_ckpt = self.num_timesteps
            state["num_timesteps"] = int(self.num_timesteps)  # the step of last.zip
            self.write_state()

        def write_state(self) -> None:
            """state.json; its ``num_timesteps`` is always that of ``last.zip`` (written only
            after it), so after a kill it never claims more than the checkpoint holds."""
            atomic_write_json(run_dir / "state.json", state)

        def _on_training_end(self) -> None:
            self.bar.close()

    return WashoutCallback()


def _validation_names(cfg: TrainConfig) -> list[str]:
    from washout_gym.train.common.run_config import split_names

    env_cfg = cfg.env.build()
    names = split_names(env_cfg.scenario_config, cfg.evaluation.split)
    if not names:
        raise ConfigError(f"{cfg.source}: evaluation.split {cfg.evaluation.split!r} has no "
                          f"scenarios")
    if cfg.evaluation.max_scenarios:
        idx = np.linspace(0, len(names) - 1, min(cfg.evaluation.max_scenarios, len(names)))
        names = [names[int(round(i))] for i in idx]
        names = list(dict.fromkeys(names))
    return names


PREVIOUS_RUN_FILES: tuple[str, ...] = OUTPUT_KINDS["train"].files
"""A run's results in its folder: a new run (not ``resume``) into a folder holding any of them
needs ``overwrite``, and removes them only after its config has been validated and its
environment and model built."""


def check_resume_folder(cfg: TrainConfig) -> None:
    """``--resume`` with no ``--output`` continues the run in the config's ``output``. Refuse
    it (:class:`CheckpointError`) when the config is another run folder's own ``config.yaml``
    whose ``output`` names a different folder (a copied or moved run, or another working
    directory: ``output`` is relative to the working directory), which would silently
    continue, and change, that other run instead."""
    if cfg.source.startswith("<"):
        return
    src = Path(cfg.source)
    home = src.parent
    if src.name != "config.yaml" or not ((home / "env.json").is_file()
                                         or (home / "last.zip").is_file()):
        return
    if home.resolve() == Path(cfg.output).resolve():
        return
    raise CheckpointError(
        f"--resume: {show(src)} is the config of the run in {show(home)}, but its 'output' "
        f"names {show(cfg.output)} (relative to the working directory: the run was copied or "
        f"moved, or this is another directory), so that run would be continued instead; "
        f"nothing was changed. Pass --output {show(home)} to continue the run the config "
        f"belongs to (or --output {show(cfg.output)} for the other)")


def train(cfg: TrainConfig, resume: bool = False, progress: bool = True,
          trust_checkpoint: bool = False, overwrite: bool = False) -> TrainResult:
    """Train (or, with ``resume``, continue from ``last.zip`` with the step count kept).

    A run folder that already holds a run (:data:`PREVIOUS_RUN_FILES`) is continued with
    ``resume`` or replaced with ``overwrite``; otherwise :class:`CheckpointError` and nothing
    changes. Everything is validated before the folder is touched.

    Ctrl-C (SIGINT) or SIGTERM stops the run at the next env step, saves ``last.zip`` and
    returns with ``interrupted = True`` (see the module docstring). ``trust_checkpoint``: allow
    resuming from an older run's pickled statistics / replay buffer.
    """
    run_dir = Path(cfg.output)
    # one writer at a time (the lock every output folder has); a run that fails leaves no
    # folder or lock file of its own behind
    with folder_in_use(run_dir, "run folder", CheckpointError):
        stop = _StopRequest()
        with stop.installed():
            return _train(cfg, run_dir, resume, progress, trust_checkpoint, stop, overwrite)


def _train(cfg: TrainConfig, run_dir: Path, resume: bool, progress: bool, trust: bool,
           stop: _StopRequest, overwrite: bool = False) -> TrainResult:
    import torch
    from stable_baselines3.common.utils import set_random_seed

    torch.set_num_threads(1)
    remove_stale_temps(run_dir, min_age_s=0.0)  # we hold the run folder's lock
    last = run_dir / "last.zip"
    if resume and not last.is_file():
        raise CheckpointError(f"--resume: no checkpoint {str(last)!r} to resume from")
    # everything is validated and built before the run folder changes: a config that fails
    # (an unknown scenario, a held-out pool, a missing file) leaves an earlier run untouched
    env_cfg = cfg.env.build()
    check_not_heldout(env_cfg, f"{cfg.source}: key 'env'")
    if cfg.evaluation.split not in TRAINING_SPLITS:
        raise ConfigError(f"{cfg.source}: key 'evaluation.split': value "
                          f"{cfg.evaluation.split!r} is not allowed; expected one of "
                          f"{list(TRAINING_SPLITS)} (held-out scenarios never select a model)")
    # a folder holding another command's output (a tuning, a fit) or a config.yaml the user
    # wrote is never written into; an earlier training run is this module's own policy
    # (--resume / --overwrite, checked by the caller)
    check_output_folder(run_dir, "train", overwrite=True, resume=True,
                        config=cfg.source)
    source = recorded_path(cfg.given, cfg.source)
    resolved = cfg.to_dict(relative_to=run_dir)
    action_names = [p.name for p in env_cfg.action]
    portable_env_spec(cfg.env.to_dict(), run_dir)  # every file it names exists and hashes
    if resume:  # the checkpoints continued were trained in the env env.json records
        check_resumed_run_env(run_dir, cfg.algo, action_names, cfg.env.to_dict())
    previous = [] if resume else [n for n in PREVIOUS_RUN_FILES if (run_dir / n).exists()]
    if previous and not overwrite:
        raise CheckpointError(
            f"run folder {show(run_dir)} already holds a run ({', '.join(previous)}); nothing "
            f"was changed. Continue it with --resume, train into another --output, or replace "
            f"it with --overwrite (overwrite=True)")
    set_random_seed(cfg.seed)
    state: dict[str, Any] = {}
    contents = None
    if resume:
        contents = read_checkpoint(last)
        stats = contents.stats if contents.stats is not None else \
            legacy_stats(last, trust) if cfg.normalize_reward else None
    else:
        stats = None
    venv = _build_env(cfg, stats)
    if resume:
        model, contents = load_model(last, cfg.algo, env=venv, trust=trust,
                                     settings=_load_settings(cfg, env_cfg.action_size),
                                     tensorboard_log=str(run_dir / "tb"))
        if cfg.algo in ("sac", "td3"):
            _restore_replay_buffer(model, contents, run_dir, trust)
        sp = run_dir / "state.json"
        if sp.is_file():
            state = read_json(sp, "training state", CheckpointError)
            if not isinstance(state, dict):
                raise CheckpointError(f"{sp}: must be a JSON object")
    else:
        model = algorithm_class(cfg.algo)(
            POLICY_ALIASES[cfg.algo], venv, seed=cfg.seed, device="cpu", verbose=0,
            tensorboard_log=str(run_dir / "tb"),
            policy_kwargs=policy_kwargs(cfg.policy) or None,
            **_sb3_kwargs(cfg, env_cfg.action_size))
    ckpt = _Checkpointer(run_dir, cfg.algo, venv)
    callback = _make_callback(cfg, run_dir, ckpt, state, progress, stop)
    for stale in previous:  # validated and built: only now is the earlier run replaced
        (run_dir / stale).unlink(missing_ok=True)
    atomic_write_yaml(run_dir / "config.yaml", resolved,
                      header=f"# resolved training config (from {source}); reproduce with: "
                             f"washout-gym train --config <this file>\n")
    write_run_env(run_dir, cfg.algo, action_names, cfg.env.to_dict())
    start_steps = int(model.num_timesteps)
    remaining = cfg.total_timesteps - start_steps
    reached = steps_reached(cfg, start_steps)
    if remaining > 0 and reached != cfg.total_timesteps:
        unit, what = steps_per_round(cfg.algo, cfg.n_envs, cfg.hyperparameters)
        since = f" from step {start_steps}" if start_steps else ""
        print(f"train {cfg.algo}: total_timesteps {cfg.total_timesteps} rounded up to "
              f"{reached} steps{since}: SB3 trains whole rounds of {unit} env steps, {what}",
              flush=True)
    t0 = time.perf_counter()
    interrupted = False
    if remaining > 0 and stop.signum is None:
        try:
            model.learn(remaining, callback=callback, reset_num_timesteps=not resume,
                        tb_log_name="run", progress_bar=False)
        except KeyboardInterrupt:  # a second Ctrl-C
            interrupted = True
    interrupted = interrupted or stop.signum is not None
    seconds = time.perf_counter() - t0
    ckpt.save(model, "last")
    if "best_score" not in state and not interrupted:
        callback.evaluate()  # a run shorter than one evaluation period still gets best.zip
    state["num_timesteps"] = int(model.num_timesteps)
    state["interrupted"] = interrupted
    state["seconds"] = state.get("seconds", 0.0) + seconds
    atomic_write_json(run_dir / "state.json", state)
    done = int(model.num_timesteps) - start_steps
    return TrainResult(run_dir, int(model.num_timesteps), float(state.get("best_score",
                                                                          math.nan)),
                       int(state.get("best_step", -1)), interrupted, seconds,
                       done / seconds if seconds > 0 else math.nan,
                       list(state.get("evaluations", [])))


def _restore_replay_buffer(model: Any, contents: Any, run_dir: Path, trust: bool) -> None:
    """The replay buffer of ``last.zip``, or an older run's ``replay_buffer.pkl`` (a pickle:
    only with ``trust``)."""
    if contents.has_replay_buffer:
        load_replay_buffer(model, contents)
        return
    pkl = run_dir / "replay_buffer.pkl"
    if pkl.is_file():
        if not trust:
            raise CheckpointError(f"{pkl}: a replay buffer stored as a Python pickle (an older "
                                  f"washout-gym), which runs code from the file when loaded; "
                                  f"refused. Resume with --trust-checkpoint "
                                  f"(trust_checkpoint=True) only if you trust the file")
        model.load_replay_buffer(pkl)
