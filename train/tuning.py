"""Static tuning: CMA-ES over the static action vector (SPEC section 9, the strongest non-RL
baseline).

The objective of a candidate vector ``a`` in [-1, 1]^d is its mean episode return over the
training scenarios in the static env variant (one action per scenario; the return is minus
the weighted perceived-error cost and limit penalties). A whole CMA-ES population is scored
at once on the native vector env: ``population x scenarios`` members, one step each.

Config (``configs/tune/*.yaml``), read strictly::

    env: {config: env/spms_static.yaml, overrides: {}}
    seed: 0              # CMA-ES seed
    budget: 240          # objective evaluations (candidate vectors) in all
    population: 12       # candidates per generation
    sigma0: 0.3          # initial step size, in action units
    output: runs/tune/spms
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.agents.io import atomic_save_figure, atomic_write_csv, atomic_write_yaml
from washout_gym.agents.static import StaticAgent
from washout_gym.envs.config import Reader, load_yaml
from washout_gym.envs.config.env import EnvConfig
from washout_gym.train.run_config import EnvSpec, read_env_spec


@dataclass(frozen=True)
class TuneConfig:
    """A tuning run (see the module docstring for the file format)."""

    env: EnvSpec = field(default_factory=lambda: EnvSpec("env/spms_static.yaml"))
    seed: int = 0
    budget: int = 240
    population: int = 12
    sigma0: float = 0.3
    output: str = "runs/tune/spms"
    source: str = "<defaults>"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["env"] = self.env.to_dict()
        d.pop("source")
        return d


def read_tune_config(path: str | Path | dict[str, Any], **overrides: Any) -> TuneConfig:
    """Read a tune config file (or mapping); ``overrides`` replace top-level keys (None
    values are ignored)."""
    if isinstance(path, dict):
        data, src = dict(path), "<tune config mapping>"
    else:
        data, src = load_yaml(path)
    data.update({k: v for k, v in overrides.items() if v is not None})
    r = Reader(data, src)
    env = read_env_spec(r.sub("env"), "env/spms_static.yaml")
    cfg = TuneConfig(
        env=env,
        seed=r.int("seed", 0, 2**31 - 1, default=0),
        budget=r.int("budget", 2, 10**7),
        population=r.int("population", 2, 10**4, default=12),
        sigma0=r.float("sigma0", 0.0, 2.0, lo_open=True, default=0.3),
        output=r.str("output"),
        source=src,
    )
    r.finish()
    if not cfg.env.build().static:
        raise r.error("env.config", cfg.env.config,
                      "a static env variant (static: true, e.g. env/spms_static.yaml)")
    return cfg


class StaticObjective:
    """Mean episode return of candidate action vectors on the training scenarios, scored in
    one batch on the native vector env (``population x scenarios`` members, one step)."""

    def __init__(self, env_cfg: EnvConfig, population: int) -> None:
        from washout_gym.envs.episodes import scenario_pool
        from washout_gym.envs.vector_env import WashoutTuningVectorEnv

        self.cfg = env_cfg
        self.names = scenario_pool(env_cfg)
        self.population = population
        self.n = population * len(self.names)
        self.env = WashoutTuningVectorEnv(self.n, env_cfg)
        self.d = len(env_cfg.action)

    def __call__(self, candidates: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(population, d)`` candidates -> mean returns ``(population,)`` and per-candidate
        means of perceived_error_rms / guard_activations / envelope_hits."""
        cand = np.asarray(candidates, dtype=np.float64)
        p = cand.shape[0]
        if p > self.population:
            raise ValueError(f"{p} candidates for an objective sized for {self.population}")
        s = len(self.names)
        actions = np.zeros((self.n, self.d))
        actions[: p * s] = np.repeat(cand, s, axis=0)
        self.env.reset(seed=0, options={"scenario": self.names * self.population})
        _, reward, _, _, info = self.env.step(actions)
        ret = reward[: p * s].reshape(p, s).mean(axis=1)
        stats = {k: np.asarray(info[k][: p * s], dtype=np.float64).reshape(p, s).mean(axis=1)
                 for k in ("perceived_error_rms", "guard_activations", "envelope_hits")}
        return ret, stats


@dataclass
class TuneResult:
    """best: the best vector found (normalised actions); best_score: its mean training
    return; reference_score: the reference drive's (a = 0); history: one row per generation."""

    best: np.ndarray
    best_score: float
    reference_score: float
    history: list[dict[str, float]]
    interrupted: bool
    agent_path: Path
    seconds: float


def run_tuning(cfg: TuneConfig, progress: bool = True) -> TuneResult:
    """Run CMA-ES and write ``best.json``, ``history.csv``, ``convergence.png`` and the
    resolved ``config.yaml`` into ``cfg.output`` (atomically, also when interrupted)."""
    import cma

    from washout_gym.envs.progress import Progress

    out = Path(cfg.output)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_yaml(out / "config.yaml", cfg.to_dict(),
                      header=f"# resolved tune config (from {cfg.source})\n")
    env_cfg = cfg.env.build()
    objective = StaticObjective(env_cfg, cfg.population)
    d = objective.d
    t0 = time.perf_counter()
    ref_ret, _ = objective(np.zeros((1, d)))
    reference_score = float(ref_ret[0])
    es = cma.CMAEvolutionStrategy(np.zeros(d), cfg.sigma0, {
        "bounds": [-1.0, 1.0], "popsize": cfg.population, "seed": cfg.seed + 1,
        "verbose": -9, "maxfevals": cfg.budget})
    best = np.zeros(d)
    best_score = reference_score
    history: list[dict[str, float]] = [{
        "generation": 0, "evaluations": 1, "best_score": best_score,
        "generation_best": reference_score, "generation_mean": reference_score,
        "sigma": cfg.sigma0, "best_perceived_error_rms": math.nan, "seconds": 0.0}]
    evals = 1
    interrupted = False
    bar = Progress(cfg.budget, "CMA-ES", "evals", enabled=progress)
    bar.update(1)
    try:
        gen = 0
        while evals < cfg.budget and not es.stop():
            xs = es.ask()
            cand = np.clip(np.array(xs), -1.0, 1.0)
            scores, stats = objective(cand)
            es.tell(xs, list(-scores))
            gen += 1
            evals += len(xs)
            j = int(np.argmax(scores))
            if scores[j] > best_score:
                best_score = float(scores[j])
                best = cand[j].copy()
            history.append({
                "generation": gen, "evaluations": evals, "best_score": best_score,
                "generation_best": float(scores[j]), "generation_mean": float(scores.mean()),
                "sigma": float(es.sigma),
                "best_perceived_error_rms": float(stats["perceived_error_rms"][j]),
                "seconds": time.perf_counter() - t0})
            bar.update(len(xs))
            bar.set_postfix(best=f"{best_score:.4g}", ref=f"{reference_score:.4g}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    params = env_cfg.action_to_params(best[None])[0]
    from washout_gym.envs.config import PARAM_INDEX

    agent = StaticAgent(
        best, tuple(p.name for p in env_cfg.action), name="tuned",
        params={p.name: float(params[PARAM_INDEX[p.name]]) for p in env_cfg.action},
        train_score=best_score, env_spec=cfg.env.to_dict(),
        extra={"reference_score": reference_score,
               "training_scenarios": list(objective.names),
               "tuner": {"method": "CMA-ES (cma)", "seed": cfg.seed, "budget": cfg.budget,
                         "population": cfg.population, "sigma0": cfg.sigma0,
                         "evaluations": evals, "interrupted": interrupted}})
    agent_path = agent.save(out / "best.json")
    write_washout_yaml(env_cfg, params, out / "washout.yaml",
                       f"CMA-ES static tuning ({cfg.source}), training score {best_score:.6g}")
    atomic_write_csv(out / "history.csv", history)
    plot_convergence(history, reference_score, out / "convergence.png")
    return TuneResult(best, best_score, reference_score, history, interrupted, agent_path,
                      time.perf_counter() - t0)


def plot_convergence(history: list[dict[str, float]], reference_score: float,
                     path: Path) -> None:
    """Best-so-far and per-generation scores against evaluations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ev = [h["evaluations"] for h in history]
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(ev, [-h["best_score"] for h in history], label="best so far", lw=2)
    ax.plot(ev, [-h["generation_mean"] for h in history], label="generation mean", alpha=0.6)
    ax.axhline(-reference_score, color="k", ls="--", lw=1, label="reference drive (a = 0)")
    ax.set_xlabel("objective evaluations (candidate vectors)")
    ax.set_ylabel("cost = - mean episode return")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_title("CMA-ES static tuning on the training scenarios")
    ax.grid(alpha=0.3)
    ax.legend()
    atomic_save_figure(fig, path)
    plt.close(fig)


def write_washout_yaml(env_cfg: EnvConfig, params: np.ndarray, path: Path, note: str) -> Path:
    """The full parameter vector ``params`` (PARAM_NAMES order) as a washout parameter file
    (the format of ``configs/washout/*.yaml``), so an env config can use the tuned set as its
    ``reference`` (then a = 0 is the tuned vector and a learner acts residually around it)."""
    from washout_gym.envs.config import PARAM_INDEX
    from washout_gym.envs.units import DEG

    def v(name: str) -> float:
        return float(params[PARAM_INDEX[name]])

    data = {
        "name": "tuned-static",
        "description": note,
        "translational": {ax: {"gain": v(f"gain_{ax}"), "omega": v(f"omega_{ax}"),
                               "zeta": v(f"zeta_{ax}"), "kp": v(f"kp_{ax}")}
                          for ax in ("x", "y", "z")},
        "rotational": {ax: {"gain": v(f"gain_{ax}"), "omega": v(f"omega_{ax}"),
                            "kp": v(f"kp_{ax}")} for ax in ("roll", "pitch", "yaw")},
        "tilt": {"gain": v("gain_tilt"), "omega": v("omega_tilt"), "zeta": v("zeta_tilt"),
                 "rate_limit_deg_s": v("tilt_rate_max") / DEG},
    }
    return atomic_write_yaml(path, data, header=f"# {note}\n")
