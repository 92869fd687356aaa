"""The per-scenario oracle: one static vector tuned on each EVALUATED scenario itself.

It is an upper bound on what static tuning can reach on those scenarios, never a result: a
report shows it as an anchor row named ``oracle...``, and each agent's share of the headroom
between the reference drive and it (:mod:`washout_gym.train.common.headline`). It is the one place
where held-out scenarios are tuned on; nothing made here may reach training, tuning or
checkpoint selection (an oracle file is an ``oracle`` agent, not a ``static`` vector, so no
env config can take it as its reference set).

How: CMA-ES per scenario, all scenarios in lockstep through the batched static env
(:func:`washout_gym.train.tuning.static.tune_lockstep`, one member per scenario x candidate), on
the headline objective, which for one scenario is the log of its perceived-error RMS (a
stroke violation disqualifies a candidate). Budget (the defaults, :class:`OracleConfig`):
240 evaluations per scenario, population 8, initial step 0.3. The reference set (a = 0) and
the ``starts`` vectors (``make experiment`` gives the tuned vector) are candidates first and
CMA-ES starts from the best of them, so the oracle is never worse than any of them on any
scenario: a bound on those anchors by construction.

Cache: the oracle file (JSON) is its own cache. Every scenario's entry carries a key, the
SHA-256 of what the entry depends on: the env's physics and action mapping
(:func:`env_digest`), the scenario (:func:`scenario_identity`: its recipe, or a recording's
data), the physics and generator code (:func:`code_digest`) and the tuner settings, every float
rounded to 12 significant digits so that a key is the same on every CPU. Rebuilding tunes
only the scenarios whose key is missing or stale (also taking entries from other oracle files
given as caches), so the committed ``docs/results/agents/oracle.json`` lets ``make
experiment`` and ``evaluate`` reuse it until the physics, the env or a scenario changes.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.agents.io import atomic_write_json
from washout_gym.agents.static import ORACLE_FORMAT
from washout_gym.envs.action import action_to_params
from washout_gym.envs.config import PARAM_INDEX
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.limits import LimitPenalty
from washout_gym.envs.scenarios.record import Scenario
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.tuning.static import Problem, tune_lockstep


@dataclass(frozen=True)
class OracleConfig:
    """Per-scenario CMA-ES settings: evaluations per scenario, population, initial step size
    [action units], CMA-ES seed, start candidates (normalised action vectors, e.g. the
    tuned vector; part of every entry's key), and the limit-use penalty weight added to the
    log error (:class:`~washout_gym.envs.limits.LimitPenalty`, the reward's limit-hit term;
    0, the default, keeps the oracle an error-only bound; part of the key when not 0)."""

    budget: int = 240
    population: int = 8
    sigma0: float = 0.3
    seed: int = 0
    starts: tuple[tuple[float, ...], ...] = ()
    limit_weight: float = 0.0

    def __post_init__(self) -> None:
        from washout_gym.envs.limits import check_limit_weight

        check_limit_weight(self.limit_weight, "oracle limit_weight")


KEY_DIGITS = 12
"""Significant digits of every float in a cache key: numpy's exp/log/sin (and libm's) differ
in the last bit between CPUs, so a key made of exact float bytes would differ between
machines; a key of rounded values is the same wherever the same settings were computed."""


def _canon(x: Any) -> Any:
    """A JSON-able, order-stable form of configuration data (dataclasses, arrays, tuples),
    floats rounded to :data:`KEY_DIGITS` significant digits."""
    if is_dataclass(x) and not isinstance(x, type):
        return _canon(asdict(x))
    if isinstance(x, dict):
        return {str(k): _canon(v) for k, v in sorted(x.items())}
    if isinstance(x, (list, tuple)):
        return [_canon(v) for v in x]
    if isinstance(x, np.ndarray):
        return _canon(x.tolist())
    if isinstance(x, np.generic):
        return _canon(x.item())
    if isinstance(x, float):
        return float(f"{x:.{KEY_DIGITS}g}")
    return x


def scenario_identity(sc: Scenario) -> str:
    """What decides a scenario's episodes, the same on every CPU: a generated scenario
    (synthetic, JSBSim) by its recipe (name, family, source and the parameters that made it,
    :func:`_canon`-rounded; the generators' code is in :func:`code_digest`), a recording by
    the bytes of its time, specific force and rates (read and resampled without
    transcendentals). Its attitude is not an input of the physics."""
    if sc.source != "file":
        return _sha({"name": sc.name, "family": sc.family, "source": sc.source,
                     "params": dict(sc.params)})
    h = hashlib.sha256()
    for a in (sc.t, sc.specific_force, sc.angular_rate):
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.hexdigest()


def _sha(data: Any) -> str:
    text = json.dumps(_canon(data), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def env_digest(cfg: EnvConfig) -> str:
    """SHA-256 of what decides a constant-parameter episode's outcome in ``cfg``: the sim
    configuration (base, limits, perception, dt, ...), the reference parameter set, the
    action mapping, the decision interval (an episode is whole intervals) and the horizon
    cap. The same for an env and its static twin, so an oracle tuned in the static variant
    is checked against the dynamic env it is evaluated in."""
    return _sha({"sim": cfg.sim, "reference": cfg.reference.values, "action": cfg.action,
                 "substeps": cfg.substeps, "max_episode_steps": cfg.max_episode_steps})


def code_digest() -> str:
    """SHA-256 of the source of the physics, of the episode runner and of the scenario
    generators (the package's ``envs/physics/``, ``envs/config/``, ``envs/episodes.py`` and
    ``envs/scenarios/``): a changed model or generator changes every oracle key."""
    import washout_gym.envs as envs

    root = Path(envs.__file__).parent
    files = sorted([*root.glob("physics/**/*.py"), *root.glob("config/*.py"),
                    *root.glob("scenarios/*.py"), root / "episodes.py"])
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def entry_key(env: str, code: str, scenario_digest: str, tuner: OracleConfig) -> str:
    """The cache key of one scenario's entry (module docstring)."""
    settings = asdict(tuner)
    if settings["limit_weight"] == 0.0:
        del settings["limit_weight"]  # the error-only oracle keeps the keys it always had
    return _sha({"env": env, "code": code, "scenario": scenario_digest,
                 "tuner": settings, "objective": "headline"})


@dataclass
class OracleResult:
    """path: the oracle file; tuned / reused: scenario names tuned now / taken from a cache;
    seconds: time spent; interrupted: Ctrl-C (the file holds what was done)."""

    path: Path
    tuned: list[str]
    reused: list[str]
    seconds: float
    interrupted: bool


def _read(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"oracle file {str(path)!r} is unreadable: {exc}") from exc
    if not isinstance(data, dict) or data.get("kind") != "oracle":
        raise CheckpointError(f"{str(path)!r} is not an oracle file (expected 'kind': "
                              f"'oracle', written by `washout-gym tune --oracle`)")
    return data


def read_oracle_files(paths: Sequence[str | Path]) -> list[dict[str, Any]]:
    """The content of each oracle file among ``paths`` that exists, in order (one that does
    not exist is skipped: it has no entry to reuse); a :class:`CheckpointError` for one that
    is unreadable or not an oracle file."""
    return [_read(p) for p in map(Path, paths) if p.is_file()]


def scenario_keys(spec: EnvSpec, names: Sequence[str], tuner: OracleConfig) -> dict[str, str]:
    """The cache key of each scenario in the env of ``spec``."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    cfg = spec.build()
    lib = ScenarioLibrary.from_config(cfg.scenario_config)
    env, code = env_digest(cfg), code_digest()
    return {n: entry_key(env, code, scenario_identity(lib.get(n)), tuner) for n in names}


def stale_scenarios(data: dict[str, Any], cfg: EnvConfig, names: Sequence[str]) -> list[str]:
    """Scenarios among ``names`` for which the oracle ``data`` (an oracle file's content) is
    not a bound in ``cfg``: no entry, or an entry whose key no longer matches (another env,
    scenario content, physics code or tuner)."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    ts = dict(data.get("tuner_settings", {}))
    ts["starts"] = tuple(tuple(x) for x in ts.get("starts", ()))
    tuner = OracleConfig(**ts)
    lib = ScenarioLibrary.from_config(cfg.scenario_config)
    env, code = env_digest(cfg), code_digest()
    entries = data.get("scenarios", {})
    return [n for n in names if n not in entries or entries[n].get("key") !=
            entry_key(env, code, scenario_identity(lib.get(n)), tuner)]


def build_oracle(spec: EnvSpec, names: Sequence[str], output: str | Path,
                 tuner: OracleConfig = OracleConfig(), caches: Sequence[str | Path] = (),
                 progress: bool = True) -> OracleResult:
    """Make (or bring up to date) the oracle file ``output`` for the scenarios ``names`` in
    the env of ``spec`` (the env the evaluation runs; the oracle tunes its static twin).
    Entries whose key matches are taken from ``output`` itself or from ``caches``; the rest
    are tuned (module docstring)."""
    out = Path(output)
    names = list(dict.fromkeys(names))
    keys = scenario_keys(spec, names, tuner)
    known: dict[str, dict[str, Any]] = {}
    for data in read_oracle_files([out, *caches]):
        for n, e in data.get("scenarios", {}).items():
            if n in keys and e.get("key") == keys[n] and n not in known:
                known[n] = e
    kept = dict(_read(out).get("scenarios", {})) if out.is_file() else {}
    todo = [n for n in names if n not in known]
    if not todo and all(kept.get(n, {}).get("key") == keys[n] for n in names):
        # everything asked for is up to date in the file itself: leave it as it is
        return OracleResult(out, [], names, 0.0, False)
    cfg = spec.build()
    static_cfg = spec.build(static=True)
    t0 = time.perf_counter()
    interrupted = False
    if todo:
        from washout_gym.envs.scenarios import ScenarioLibrary

        lib = ScenarioLibrary.from_config(cfg.scenario_config)
        problems = [Problem(n, (n,), (lib.entry(n).family,)) for n in todo]
        results, _, interrupted = tune_lockstep(
            static_cfg, problems, "headline", tuner.budget, tuner.population, tuner.sigma0,
            tuner.seed, progress, desc=f"oracle CMA-ES ({len(todo)} scenarios)",
            starts=[np.asarray(x) for x in tuner.starts],
            penalties=LimitPenalty.of(static_cfg.reward, tuner.limit_weight))
        for r in results:
            params = action_to_params(static_cfg, r.action[None])[0]
            known[r.problem.label] = {
                "key": keys[r.problem.label],
                "action": [float(x) for x in r.action],
                "params": {p.name: float(params[PARAM_INDEX[p.name]]) for p in cfg.action},
                "perceived_error_rms": float(r.stats["perceived_error_rms"][0]),
                "reference_perceived_error_rms": float(
                    r.reference_stats["perceived_error_rms"][0]),
                "guard_activations": float(r.stats["guard_activations"][0]),
                "evaluations": r.evaluations, "converged": r.converged}
    seconds = time.perf_counter() - t0
    kept.update(known)
    data = {
        "format": ORACLE_FORMAT, "kind": "oracle", "name": "oracle",
        "note": "UPPER BOUND: one static vector per scenario, tuned on that scenario itself "
                "(held-out scenarios included); not a result, never a training input",
        "action_names": [p.name for p in cfg.action], "env": spec.to_dict(),
        "env_digest": env_digest(cfg), "code_digest": code_digest(),
        "tuner": {"method": "CMA-ES (cma) per scenario, in lockstep through the batched "
                            "static env", "objective": "log perceived-error RMS",
                  "budget_per_scenario": tuner.budget, "population": tuner.population,
                  "sigma0": tuner.sigma0, "seed": tuner.seed,
                  "starts": "the reference (a = 0) and the vectors of tuner_settings.starts",
                  "limit_weight": tuner.limit_weight,
                  "last_run": {"tuned": len(todo), "reused": len(names) - len(todo),
                               "seconds": round(seconds, 1), "interrupted": interrupted}},
        "tuner_settings": asdict(tuner),
        "scenarios": {n: kept[n] for n in sorted(kept)},
    }
    atomic_write_json(out, data)
    return OracleResult(out, todo, [n for n in names if n not in todo], seconds, interrupted)


def start_vectors(paths: Sequence[str | Path], action_names: Sequence[str]
                  ) -> tuple[tuple[float, ...], ...]:
    """The actions of static agent files (``tune`` outputs) as oracle start candidates; a
    :class:`CheckpointError` if one was made for another action set."""
    from washout_gym.agents.static import StaticAgent

    out = []
    for p in paths:
        a = StaticAgent.load(p)
        if tuple(a.action_names or ()) != tuple(action_names):
            raise CheckpointError(f"{p}: a vector for {list(a.action_names or ())}, the oracle "
                                  f"tunes {list(action_names)}")
        out.append(tuple(float(x) for x in a.action))
    return tuple(out)
