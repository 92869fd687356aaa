"""The experiment pipeline (``washout-gym experiment``, ``make experiment``, ``make demo``).

1. static tuning (CMA-ES, :attr:`ExperimentConfig.tune_config`) on the training scenarios ->
   the ``tuned`` anchor; when the tune config has a ``front:``, the static Pareto front over the
   limit-use penalty weight (:func:`~washout_gym.train.tuning.static.run_front`, started from
   the tuned vector), each point evaluated as a static agent ``front_w<weight>``;
2. training (:attr:`~ExperimentConfig.train_configs`) once per seed, runs named
   ``<config stem>_s<seed>``; the closed-loop policy search
   (:attr:`~ExperimentConfig.policy_configs`, ``washout-gym tune --policy``) likewise, each
   selected policy copied as ``<config stem>_s<seed>.json``
   (:attr:`~ExperimentConfig.config_seeds` gives a config its own seeds); with
   :attr:`~ExperimentConfig.context`, a context agent fitted per seed
   (``context_s<seed>.json``); with :attr:`~ExperimentConfig.forecast`, the causal MPC's
   learned cue forecast (``washout-gym fit-forecast``: deterministic, so once, not per seed)
   into ``<agents>/forecast/``, evaluated as ``mpc_adaptive`` (``prediction: adaptive``). The
   configs named in :attr:`~ExperimentConfig.centre_on_tuned` act around this run's tuned vector
   (``env.overrides.reference``: ``<agents>/tuned.json``), so that such a learner's a = 0, and
   the shadow of its reward, is the ``tuned`` anchor it is compared with;
3. the per-scenario ``oracle`` on the evaluated split (an upper bound;
   :mod:`washout_gym.train.tuning.oracle`; each scenario's search starts from the better of the
   reference and the tuned vector, so it bounds both), reusing every up-to-date entry of the
   agents folder's ``oracle.json`` and of the oracle cache files;
4. evaluation of the anchors (``still``, ``reference``, ``tuned``, ``oracle``) and every
   trained agent on the evaluated split (held-out by default), writing the results folder
   (report.md, CSVs, plots) and ``agents.txt``.

The evaluated agents are copied into the agents folder (default ``<output>/agents``;
:mod:`washout_gym.train.experiment.copies`) and listed, one ``[NAME=]KIND[:PATH]`` spec per
line with paths relative to the working directory, in ``<output>/agents.txt``, so that
``washout-gym evaluate --agents $(cat <output>/agents.txt)`` re-evaluates them. Progress is
printed as ``[k/4]`` lines; an interrupt (Ctrl-C) ends the pipeline between two steps with
:attr:`ExperimentResult.interrupted` set, every finished step's output kept.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from washout_gym.envs.config.env import SCENARIO_SPLITS
from washout_gym.envs.util.errors import ConfigError, InputError
from washout_gym.envs.util.io import atomic_write_text, folder_in_use
from washout_gym.train.experiment.copies import copy_sb3_run, relative

if TYPE_CHECKING:
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.learning.context import ContextFitConfig
    from washout_gym.train.learning.training import TrainConfig
    from washout_gym.train.tuning.forecast import ForecastFitConfig
    from washout_gym.train.tuning.policy_search import PolicyConfig


@dataclass(frozen=True)
class ExperimentConfig:
    """What an experiment runs (the ``washout-gym experiment`` options, as data).

    Paths are as the user wrote them (``pkg:`` names for shipped configs); ``runs`` holds the
    tuner output and the training runs, ``output`` the results folder.
    """

    tune_config: str = "pkg:tune/spms.yaml"
    train_configs: tuple[str, ...] = ()
    policy_configs: tuple[str, ...] = ()
    """Closed-loop policy-search configs (``washout-gym tune --policy``), each run per seed."""
    policy_generations: int | None = None
    """CMA-ES generations of every policy search (None: each config's own)."""
    config_seeds: tuple[tuple[str, tuple[int, ...]], ...] = ()
    """``(config stem, seeds)`` pairs: those configs' seeds instead of :attr:`seeds`."""
    centre_on_tuned: tuple[str, ...] = ()
    """Stems of the train / policy configs that act around this run's tuned vector."""
    context: str | None = None
    """A bank JSON: fit a context agent per seed on it (None: no context agent)."""
    forecast: str | None = None
    """A fit-forecast config: fit the causal MPC's learned cue forecast on it and evaluate
    ``mpc_adaptive`` (None: not)."""
    seeds: tuple[int, ...] = (0,)
    total_timesteps: int | None = None
    tune_budget: int | None = None
    runs: str = "runs/experiment"
    output: str = "results/experiment"
    agents_dir: str | None = None
    split: str = "heldout"
    scenarios: tuple[str, ...] | None = None
    eval_seeds: tuple[int, ...] = (0,)
    env_config: str = "pkg:env/spms.yaml"
    oracle_budget: int | None = None
    oracle_cache: tuple[str, ...] = ()
    oracle_start: tuple[str, ...] | None = None
    oracle: bool = True
    skip_existing: bool = False
    plots: bool = True

    def __post_init__(self) -> None:
        allowed = [s for s in SCENARIO_SPLITS if s != "train"]
        if self.split not in allowed:
            raise ConfigError(f"experiment split {self.split!r} is not allowed; allowed: "
                              f"{allowed} (never the training split the tuner and the "
                              f"agents learnt on)")
        from washout_gym.train.common.run_config import check_seeds

        # checked before anything runs: a bad seed found by the last step would waste them all
        check_seeds(self.seeds, "experiment seeds (--seeds)")
        check_seeds(self.eval_seeds, "experiment evaluation seeds (--eval-seeds)")
        stems = [Path(c).stem for c in (*self.train_configs, *self.policy_configs)]
        for stem, seeds in self.config_seeds:
            if stem not in stems:
                raise ConfigError(f"experiment config seeds {stem!r}: no train or policy "
                                  f"config has that stem; the stems are {stems}")
            check_seeds(seeds, f"experiment config seeds {stem!r} (--config-seeds)")
        unknown = [c for c in self.centre_on_tuned if c not in stems]
        if unknown:
            raise ConfigError(f"experiment centre_on_tuned {unknown}: no train or policy config "
                              f"has that stem; the stems are {stems}")
        if self.policy_generations is not None and self.policy_generations < 1:
            raise ConfigError(f"experiment policy generations {self.policy_generations}: "
                              f"expected at least 1")

    def seeds_of(self, config: str) -> tuple[int, ...]:
        """The seeds ``config`` (a train or policy config) is run with."""
        return dict(self.config_seeds).get(Path(config).stem, self.seeds)

    @property
    def agents_folder(self) -> Path:
        """Where the evaluated agents are copied (default ``<output>/agents``)."""
        return Path(self.agents_dir) if self.agents_dir else Path(self.output) / "agents"


@dataclass
class ExperimentResult:
    """What an experiment produced: the evaluated agent specs, the report's files, the time."""

    specs: list[str] = field(default_factory=list)
    paths: dict[str, Any] = field(default_factory=dict)
    """What :func:`washout_gym.train.evaluation.report.write` returned (files, headline)."""
    seconds: float = 0.0
    interrupted: bool = False


def run_experiment(cfg: ExperimentConfig, progress: bool = True,
                   command: str | None = None) -> ExperimentResult:
    """Tune the static vector, train and fit the requested agents, build the oracle (unless
    ``cfg.oracle`` is false), then evaluate anchors and agents into the results folder.
    ``command``: the command line recorded in the report (None: not recorded)."""
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation import report
    from washout_gym.train.evaluation.evaluation import evaluate

    t0 = time.perf_counter()
    runs = Path(cfg.runs)
    out = Path(cfg.output)
    agents_dir = cfg.agents_folder  # made by the first step that copies an agent into it
    result = ExperimentResult()
    _check_inputs(cfg, runs)  # before the tuning: an error found after it would waste it
    try:
        tuned = _tune(cfg, runs, agents_dir, progress)
        front = _front(cfg, runs, agents_dir, progress)
    except KeyboardInterrupt:
        result.interrupted = True
        return result
    specs = ["still", "reference", f"tuned=tuned:{relative(tuned)}", *front]

    def centre(config: str) -> str | None:
        return str(tuned.resolve()) if Path(config).stem in cfg.centre_on_tuned else None

    learners = [(_train, c) for c in cfg.train_configs] + \
        [(_policy, c) for c in cfg.policy_configs]
    for learn, config in learners:   # SB3 training runs, then policy searches
        spec = learn(cfg, config, runs, agents_dir, progress, centre(config))
        if spec is None:
            result.interrupted = True
            return result
        specs.extend(spec)
    env = EnvSpec(cfg.env_config)
    if cfg.context:
        specs.extend(_context(cfg, agents_dir, progress))
    if cfg.forecast:
        specs.extend(_forecast(cfg, agents_dir, progress))
    if cfg.oracle:
        oracle = _oracle(cfg, env, tuned, agents_dir, progress)
        if oracle is None:
            result.interrupted = True
            return result
        specs.append(oracle)
    print(f"[4/4] evaluating {len(specs)} agents on the {cfg.split} split -> {out}",
          flush=True)
    with folder_in_use(out, "results folder", InputError):  # one writer per results folder
        res = evaluate(specs, split=None if cfg.scenarios else cfg.split,
                       scenarios=list(cfg.scenarios) if cfg.scenarios else None,
                       seeds=list(cfg.eval_seeds), env_config=env, plots=cfg.plots,
                       progress=progress, command=command)
        paths = report.write(res, out, plots=cfg.plots)
    atomic_write_text(out / "agents.txt", "\n".join(specs) + "\n")
    result.specs = specs
    result.paths = dict(paths)
    result.seconds = time.perf_counter() - t0
    return result


def _check_inputs(cfg: ExperimentConfig, runs: Path) -> None:
    """Read and check every input of the later steps as those steps will, with the same
    errors, before any work: the evaluated scenarios (unknown ``--scenarios`` names refused),
    the tune config, every train config (each of its seeds, the ``total_timesteps``
    override) and policy-search config (each of its seeds, ``--policy-generations``), the
    ``--context`` fit's env and bank (:func:`~washout_gym.train.learning.context.read_fit_inputs`),
    the ``--forecast`` config (unless ``--skip-existing`` keeps its fit), and with the oracle,
    the ``--oracle-start`` files (static agents over the env's action,
    :func:`~washout_gym.train.tuning.oracle.start_vectors`) and the oracle files it reuses
    (the agents folder's ``oracle.json`` and ``--oracle-cache``, when they exist:
    :func:`~washout_gym.train.tuning.oracle.read_oracle_files`).

    Left to their steps, as they need what an earlier step writes: until the tuning has
    written this run's tuned set (``<runs>/tuned/washout.yaml``), a config that acts around it
    is read around a stand-in, the reference set of the tune config's env, the one the tuner
    starts from (the tuned set is checked against the config's action ranges again when the
    training / policy step reads it); the oracle's default start, the tuned vector, is read by
    the oracle step. A missing ``--oracle-cache`` file is no error (nothing to reuse), as in
    the oracle step."""
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation.splits import select_scenarios
    from washout_gym.train.tuning.static import read_tune_config

    env = EnvSpec(cfg.env_config)
    select_scenarios(env, None if cfg.scenarios else cfg.split,
                     list(cfg.scenarios) if cfg.scenarios else None)
    tc = read_tune_config(cfg.tune_config, output=str(runs / "tuned"), budget=cfg.tune_budget)
    tuned = runs / "tuned" / "washout.yaml"
    # the stand-in is a path as a config names it (a pkg: name, say): not resolved here
    tuned = tuned.resolve() if tuned.is_file() else Path(tc.env.build().reference.source)
    for config in cfg.train_configs:
        centre = str(tuned) if Path(config).stem in cfg.centre_on_tuned else None
        for seed in cfg.seeds_of(config):
            _train_config(cfg, config, seed, runs, tuned, centre)
    for config in cfg.policy_configs:
        centre = str(tuned) if Path(config).stem in cfg.centre_on_tuned else None
        for seed in cfg.seeds_of(config):
            _policy_config(cfg, config, seed, runs, centre)
    if cfg.context:
        from washout_gym.train.learning.context import read_fit_inputs

        read_fit_inputs(_context_config(cfg, cfg.seeds[0]))  # the same for every seed
    if cfg.forecast and not _forecast_kept(cfg, cfg.agents_folder / "forecast"):
        _forecast_config(cfg)
    if cfg.oracle:
        from washout_gym.train.tuning.oracle import read_oracle_files, start_vectors

        if cfg.oracle_start is not None:
            start_vectors(list(cfg.oracle_start), [p.name for p in env.build().action])
        read_oracle_files([cfg.agents_folder / "oracle.json", *cfg.oracle_cache])


def _train_config(cfg: ExperimentConfig, train_config: str, seed: int, runs: Path,
                  tuned: Path, centre: str | None) -> TrainConfig:
    """``train_config`` as the experiment trains it with ``seed``: its run in
    ``<runs>/<config stem>_s<seed>``, the ``total_timesteps`` override, ``tuned`` (a washout
    parameter file) as the tuned reference of a config with ``env.reference_from_tuning``,
    ``centre`` (when given) as its ``env.overrides.reference``."""
    from washout_gym.train.learning.training import read_train_config

    return read_train_config(train_config, seed=seed, tuned_reference=str(tuned),
                             reference=centre,
                             output=str(runs / f"{Path(train_config).stem}_s{seed}"),
                             total_timesteps=cfg.total_timesteps)


def _tune(cfg: ExperimentConfig, runs: Path, agents_dir: Path, progress: bool) -> Path:
    from washout_gym.train.tuning.static import read_tune_config, run_tuning

    tune_cfg = read_tune_config(cfg.tune_config, output=str(runs / "tuned"),
                                budget=cfg.tune_budget)
    best_json = runs / "tuned" / "best.json"
    if not (cfg.skip_existing and best_json.is_file()):
        print(f"[1/4] static tuning ({tune_cfg.budget} evaluations, objective "
              f"{tune_cfg.objective}) -> {best_json}", flush=True)
        res = run_tuning(tune_cfg, progress=progress, overwrite=True)  # the experiment re-runs
        if res.interrupted:
            raise KeyboardInterrupt
        if tune_cfg.objective == "headline":
            print(f"      training headline {100 * math.expm1(-res.best_score):+.1f} % vs the "
                  f"reference, {res.seconds:.0f} s", flush=True)
        else:
            print(f"      training score {res.best_score:.5g} (reference "
                  f"{res.reference_score:.5g}), {res.seconds:.0f} s", flush=True)
    if not (runs / "tuned" / "washout.yaml").is_file():
        from washout_gym.train.tuning.static import export_washout

        export_washout(best_json)
    dest = agents_dir / "tuned.json"
    # made here, not when the experiment starts: one that fails before (a missing tune
    # config, say) leaves no empty agents folder behind
    agents_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(best_json, dest)
    return dest


def _front(cfg: ExperimentConfig, runs: Path, agents_dir: Path, progress: bool) -> list[str]:
    """The static Pareto front of the tune config (none without ``front:``), its agent files
    copied into ``<agents_dir>/front/``; the specs of its points other than the tuned
    vector."""
    from washout_gym.train.tuning.static import front_name, read_tune_config, run_front

    tc = read_tune_config(cfg.tune_config, output=str(runs / "tuned"), budget=cfg.tune_budget)
    if not tc.front.weights:
        return []
    src = runs / "tuned" / "front"
    done = src / "front.json"
    want = sorted(set(tc.front.weights) | {tc.limit_weight})
    have = []
    if cfg.skip_existing and done.is_file():
        have = sorted(p["weight"] for p in json.loads(done.read_text())["points"])
    if have != want:
        print(f"[1/4] static Pareto front: limit weights {list(tc.front.weights)}, "
              f"{tc.front.budget or tc.budget} evaluations each -> {src}", flush=True)
        res = run_front(tc, start=runs / "tuned" / "best.json", progress=progress,
                        overwrite=True)
        if res.interrupted:
            raise KeyboardInterrupt
        print(f"      {len(res.points)} points in {res.seconds:.0f} s", flush=True)
    dest = agents_dir / "front"
    dest.mkdir(parents=True, exist_ok=True)
    specs = []
    for p in json.loads(done.read_text())["points"]:
        if p["weight"] == tc.limit_weight:
            continue  # the tuned anchor is the front's point at the config's weight
        shutil.copyfile(src / p["agent"], dest / p["agent"])
        specs.append(f"{front_name(p['weight'])}=static:{relative(dest / p['agent'])}")
    for f in ("front.json", "front.csv"):
        shutil.copyfile(src / f, dest / f)
    return specs


def _context(cfg: ExperimentConfig, agents_dir: Path, progress: bool) -> list[str]:
    """A context agent fitted per seed on the bank ``cfg.context``; their specs."""
    from washout_gym.train.learning.context import fit_context

    specs = []
    for seed in cfg.seeds:
        dest = agents_dir / f"context_s{seed}.json"
        print(f"[2/4] fitting a context agent on the bank {cfg.context}, seed {seed} -> "
              f"{dest}", flush=True)
        fit = fit_context(_context_config(cfg, seed), dest, progress=progress)
        print(f"      validation headline {100 * fit.validation_headline:+.1f} %, "
              f"{fit.seconds:.0f} s", flush=True)
        specs.append(f"context_s{seed}=context:{relative(dest)}")
    return specs


def _context_config(cfg: ExperimentConfig, seed: int) -> ContextFitConfig:
    """The context fit of ``seed`` on the bank ``cfg.context`` in the experiment's env."""
    from washout_gym.train.learning.context import ContextFitConfig

    assert cfg.context is not None
    return ContextFitConfig(bank=cfg.context, env=cfg.env_config, seed=seed)


def _forecast_config(cfg: ExperimentConfig) -> ForecastFitConfig:
    """The fit-forecast config ``cfg.forecast`` as read, its env the experiment's."""
    from dataclasses import replace

    from washout_gym.train.tuning.forecast import ForecastFitConfig

    assert cfg.forecast is not None
    return replace(ForecastFitConfig.read(cfg.forecast), env=cfg.env_config)


def _forecast_kept(cfg: ExperimentConfig, dest: Path) -> bool:
    """Whether ``--skip-existing`` keeps the learned cue forecast found in ``dest``."""
    return cfg.skip_existing and all((dest / f).is_file() for f in
                                     ("mpc.yaml", "adaptive.yaml", "forecaster.json"))


def _forecast(cfg: ExperimentConfig, agents_dir: Path, progress: bool) -> list[str]:
    """The learned cue forecast fitted on ``cfg.forecast`` (its env: the experiment's), written
    into ``<agents>/forecast/``; the spec of the MPC that flies it with ``prediction:
    adaptive`` (the line chosen on validation, docs/results/mpc/adaptive; the folder's
    ``mpc.yaml``, the learned forecast alone, is the ablation)."""
    from washout_gym.train.tuning.forecast import fit_forecast

    dest = agents_dir / "forecast"
    specs = [f"mpc_adaptive=mpc:{relative(dest / 'adaptive.yaml')}"]
    if _forecast_kept(cfg, dest):
        print(f"[2/4] learned cue forecast: kept {dest} (--skip-existing)", flush=True)
        return specs
    print(f"[2/4] fitting the causal MPC's learned cue forecast ({cfg.forecast}) -> {dest}",
          flush=True)
    fit = fit_forecast(_forecast_config(cfg), dest, progress=print if progress else None,
                       overwrite=True)
    fc = fit.forecaster
    print(f"      {fc.lags} lags every {fc.lag_steps} sim steps, ridge {fc.fit['ridge']:g}: "
          f"validation forecast error {fc.fit['validation_error']:.4f} (holding the present "
          f"sample: {fit.hold_validation_error:.4f}), {fit.seconds:.0f} s", flush=True)
    return specs


def _oracle(cfg: ExperimentConfig, env: EnvSpec, tuned: Path, agents_dir: Path,
            progress: bool) -> str | None:
    """The per-scenario oracle on the evaluated scenarios; its spec (None when
    interrupted)."""
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.tuning.oracle import OracleConfig, build_oracle, start_vectors

    names = list(cfg.scenarios) if cfg.scenarios else ScenarioLibrary.from_config(
        env.build().scenario_config).names(cfg.split)
    starts = start_vectors(list(cfg.oracle_start) if cfg.oracle_start is not None
                           else [tuned], [p.name for p in env.build().action])
    tuner = OracleConfig(**({"budget": cfg.oracle_budget} if cfg.oracle_budget else {}),
                         starts=starts)
    print(f"[3/4] oracle on the {len(names)} evaluated scenarios ({tuner.budget} "
          f"evaluations each) -> {agents_dir / 'oracle.json'}", flush=True)
    o = build_oracle(env, names, agents_dir / "oracle.json", tuner,
                     caches=list(cfg.oracle_cache), progress=progress)
    print(f"      {len(o.tuned)} tuned in {o.seconds:.0f} s, {len(o.reused)} up to date",
          flush=True)
    if o.interrupted:
        return None
    return f"oracle=oracle:{relative(o.path)}"


def _policy_config(cfg: ExperimentConfig, policy_config: str, seed: int, runs: Path,
                   centre: str | None) -> PolicyConfig:
    """``policy_config`` as the experiment searches it with ``seed``: its run in
    ``<runs>/<config stem>_s<seed>``, the ``--policy-generations`` override, ``centre``
    (when given) as its ``env.overrides.reference``."""
    from washout_gym.train.tuning.policy_search import read_policy_config

    return read_policy_config(policy_config, reference=centre, seed=seed,
                              output=str(runs / f"{Path(policy_config).stem}_s{seed}"),
                              generations=cfg.policy_generations)


def _policy(cfg: ExperimentConfig, policy_config: str, runs: Path, agents_dir: Path,
            progress: bool, centre: str | None) -> list[str] | None:
    """Run the policy search of ``policy_config`` once per seed (around ``centre`` when given:
    its ``env.overrides.reference``); the specs of the selected policies, copied into
    ``agents_dir`` (None when interrupted)."""
    from washout_gym.agents.policy import PolicyAgent
    from washout_gym.train.tuning.policy_search import run_policy_search

    stem = Path(policy_config).stem
    specs = []
    for seed in cfg.seeds_of(policy_config):
        pc = _policy_config(cfg, policy_config, seed, runs, centre)
        done = Path(pc.output) / "policy.json"
        if not (cfg.skip_existing and done.is_file()):
            print(f"[2/4] policy search {stem} seed {seed} ({pc.generations} generations of "
                  f"{pc.population}) -> {pc.output}", flush=True)
            res = run_policy_search(pc, progress=progress, overwrite=True)
            if res.interrupted:
                return None
            now = 100 * math.expm1(res.validation["headline_log"])
            base = 100 * math.expm1(res.base_validation["headline_log"])
            print(f"      validation headline {now:+.1f} % (zero policy {base:+.1f} %) at "
                  f"generation {res.generation}, {res.seconds:.0f} s", flush=True)
        dest = PolicyAgent.load(done).save(agents_dir / f"{stem}_s{seed}.json")
        specs.append(f"{stem}_s{seed}=policy:{relative(dest)}")
    return specs


def _train(cfg: ExperimentConfig, train_config: str, runs: Path, agents_dir: Path,
           progress: bool, centre: str | None = None) -> list[str] | None:
    """Train ``train_config`` once per seed (around ``centre`` when given: its
    ``env.overrides.reference``); the specs of the copied models (None when interrupted)."""
    from washout_gym.train.learning.training import train

    stem = Path(train_config).stem
    specs = []
    for seed in cfg.seeds_of(train_config):
        tc = _train_config(cfg, train_config, seed, runs, runs / "tuned" / "washout.yaml",
                           centre)
        done = (Path(tc.output) / "best.zip").is_file() and \
            (Path(tc.output) / "state.json").is_file()
        if not (cfg.skip_existing and done):
            print(f"[2/4] training {stem} seed {seed} ({tc.total_timesteps} steps) -> "
                  f"{tc.output}", flush=True)
            tr = train(tc, progress=progress, overwrite=True)  # the experiment re-runs
            if tr.interrupted:
                return None
            print(f"      {tr.steps_per_second:.0f} steps/s, {tr.seconds:.0f} s; best "
                  f"validation score {tr.best_score:.5g} at step {tr.best_step}", flush=True)
        dest = copy_sb3_run(Path(tc.output), agents_dir / f"{stem}_s{seed}")
        specs.append(f"{stem}_s{seed}={tc.algo}:{relative(dest)}")
    return specs
