"""Fit the causal MPC's learned cue forecast (:mod:`washout_gym.agents.forecast`, docs/physics.md
§9.8) on the training split, and choose its settings on the validation split.

For every candidate (number of lags x lag spacing x ridge weight of the config), the linear map
from the cue's past to its change at the knots ahead is solved by ridge regression on samples
of the training scenarios (one sample every ``stride_steps`` sim steps, each family weighing
the same, as the headline weighs them); the candidate whose forecast error on the validation
scenarios is smallest is written. The error is the mean square of the forecast's normalised
error (each channel divided by its scale) over the knots and channels, family-weighted;
``skill`` = 1 - error / the error of holding the present sample (``prediction: hold``).

**Seeds.** The fit is deterministic; ``seed`` 0 fits on the training split as it is. A seed
S >= 1 fits on a bootstrap resample of it instead (each family's scenarios drawn with
replacement, as many as it has, ``numpy.random.default_rng(S)``): the spread over seeds is the
forecast's sensitivity to which training flights it saw. The candidates are always chosen on
the whole validation split.

Held-out scenarios never enter: the config names splits, the fit reads ``train`` to fit and
``validation`` to choose, and refuses anything else (:data:`FIT_SPLITS`).

Outputs in the output folder: ``forecaster.json`` (the forecaster), ``mpc.yaml`` (the MPC
settings that fly it: ``mpc:<folder>/mpc.yaml``), ``adaptive.yaml`` (the MPC with
``prediction: adaptive`` on it: docs/physics.md §9.8) and ``fit.csv`` (every candidate's
scores).
"""

from __future__ import annotations

import hashlib
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.forecast import CueForecaster
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.common.output_folder import check_output_folder

Array = NDArray[np.float64]

FIT_SPLITS = ("train", "validation")
"""The only splits a forecast is fitted (``train``) and chosen (``validation``) on."""

ADAPTIVE_DECAY_S = 3.0
"""The decay expert's time constant [s] in the written ``adaptive.yaml`` unless the config's
``mpc`` sets ``decay_time_s`` (the causal decay chosen on validation, configs/mpc/decay_3s.yaml)."""

DECAY_BASELINES_S = (1.0, 3.0)
"""Time constants [s] of the ``prediction: decay`` baselines whose validation forecast error
the fit reports beside holding the present sample (the MPC's default 1 s, and 3 s)."""


@dataclass(frozen=True)
class ForecastFitConfig:
    """What the fit reads and tries (SI; module docstring).

    env: the env config whose sim step and scenario library the forecast is for.
    lags: candidate numbers of past samples (the present included). lag_steps: candidate sim
    steps between them. knots / knot_steps: the forecast's knots ahead (its reach is
    knots x knot_steps sim steps; the MPC's horizon of 3 s at 0.01 s is 30 x 10). ridge:
    candidate ridge weights [-, on normalised inputs, per unit of total sample weight].
    stride_steps: sim steps between two training samples of a scenario. mpc: settings of the
    written ``mpc.yaml`` beside ``prediction: learned`` (the MPC's keys).
    """

    env: str = "pkg:env/spms.yaml"
    lags: tuple[int, ...] = (5, 10, 20)
    lag_steps: tuple[int, ...] = (2, 5, 10)
    knots: int = 30
    knot_steps: int = 10
    ridge: tuple[float, ...] = (1e-4, 1e-3, 1e-2, 1e-1)
    stride_steps: int = 10
    mpc: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def read(cls, path: str | Path) -> ForecastFitConfig:
        """The config of a YAML file of these keys (all optional), read strictly."""
        from washout_gym.envs.config.reader import Reader, load_yaml

        data, src = load_yaml(path)
        r = Reader(data, src)
        d = cls()
        r.str("description", default="")
        env = r.path("env", default=d.env, what="env config")

        def ints(key: str, default: tuple[int, ...], hi: int) -> tuple[int, ...]:
            raw = r.raw(key, list(default))
            vals = raw if isinstance(raw, list) else [raw]
            if not vals:
                raise r.error(key, raw, f"a non-empty list of integers in [1, {hi}]")
            for v in vals:
                if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= hi:
                    raise r.error(key, raw, f"an integer or a list of integers in [1, {hi}]")
            return tuple(int(v) for v in vals)

        def floats(key: str, default: tuple[float, ...]) -> tuple[float, ...]:
            raw = r.raw(key, list(default))
            vals = raw if isinstance(raw, list) else [raw]
            if not vals:
                raise r.error(key, raw, "a non-empty list of non-negative numbers")
            return tuple(r.check_float(key, v, 0.0, 1e6) for v in vals)

        out = cls(env=env, lags=ints("lags", d.lags, 200),
                  lag_steps=ints("lag_steps", d.lag_steps, 1000),
                  knots=r.int("knots", 1, 1000, default=d.knots),
                  knot_steps=r.int("knot_steps", 1, 1000, default=d.knot_steps),
                  ridge=floats("ridge", d.ridge),
                  stride_steps=r.int("stride_steps", 1, 10_000, default=d.stride_steps),
                  mpc=tuple(sorted(_mpc_keys(r).items())))
        r.finish()
        return out


def _mpc_keys(r: Any) -> dict[str, Any]:
    """The ``mpc`` mapping of the config, checked now by the MPC's own strict reader
    (:meth:`~washout_gym.agents.mpc.MPCSettings.from_reader`), so that a wrong key fails the
    fit, not the first evaluation of its output."""
    from washout_gym.agents.mpc import MPCSettings
    from washout_gym.envs.config.reader import Reader

    if not r.has("mpc"):
        return {}
    raw = r.raw("mpc")
    if not isinstance(raw, dict):
        raise r.error("mpc", raw, "a mapping of MPC settings (agents/mpc.py MPCSettings)")
    bad = sorted(set(raw) & {"prediction", "forecaster"})
    if bad:
        raise r.error("mpc", raw, f"MPC settings other than {bad} (the fit sets those)")
    MPCSettings.from_reader(Reader(dict(raw), r.source, "mpc.", r.base))
    return dict(raw)


@dataclass(frozen=True)
class Candidate:
    """One candidate's settings and scores (a row of ``fit.csv``)."""

    lags: int
    lag_steps: int
    ridge: float
    train_error: float
    validation_error: float
    validation_skill: float


@dataclass(frozen=True)
class ForecastFit:
    """The fit's result: the chosen forecaster, every candidate, the hold baseline's errors,
    the files written and the seconds it took."""

    forecaster: CueForecaster
    candidates: tuple[Candidate, ...]
    hold_train_error: float
    hold_validation_error: float
    folder: Path
    seconds: float


class _Data:
    """The cue w = (f + g e_z, ω) of each scenario of a split at the sim step, and the family
    weights (each family weighs 1 in total, spread over its scenarios' samples)."""

    def __init__(self, bank: Any, lib: Any, names: Sequence[str], g: float) -> None:
        self.names = list(names)
        self.cues: list[Array] = []
        for n in self.names:
            w = np.array(bank.rows(n), dtype=np.float64)
            w[:, 2] += g
            self.cues.append(w)
        fam = [lib.entry(n).family for n in self.names]
        self.family = fam
        self.n_families = len(set(fam))

    def sample_weights(self, stride: int) -> list[float]:
        """Per scenario, the weight of each of its samples."""
        count: dict[str, int] = {}
        for f, w in zip(self.family, self.cues, strict=True):
            count[f] = count.get(f, 0) + len(range(0, len(w), stride))
        return [1.0 / (self.n_families * count[f]) for f in self.family]

    def digest(self) -> str:
        """SHA-256 of the names and samples (the fit's record)."""
        h = hashlib.sha256()
        for n, w in zip(self.names, self.cues, strict=True):
            h.update(n.encode())
            h.update(np.ascontiguousarray(w).tobytes())
        return h.hexdigest()


def design(cue: Array, lags: int, lag_steps: int, knots: int, knot_steps: int,
           stride: int) -> tuple[Array, Array, NDArray[np.int64]]:
    """``(past (S, K, 6), change (S, H, 6), present rows (S,))`` of one scenario's cue ``(n, 6)``:
    at every ``stride``-th sim step k, the samples k, k - m, ... (before row 0 the first row)
    and the change ``w(k + (h+1) n) - w(k)`` (past the last row the last row: the env holds
    it)."""
    n = len(cue)
    ks = np.arange(0, n, stride, dtype=np.int64)
    past_rows = np.maximum(ks[:, None] - lag_steps * np.arange(lags)[None, :], 0)
    ahead_rows = np.minimum(ks[:, None] + knot_steps * (np.arange(knots)[None, :] + 1), n - 1)
    past = cue[past_rows]
    change = cue[ahead_rows] - cue[ks][:, None, :]
    return past, change, ks


def resample_names(names: Sequence[str], families: Sequence[str], seed: int) -> list[str]:
    """``names`` for seed 0; for seed S >= 1, each family's names drawn with replacement (as
    many as it has; module docstring), in family order."""
    if seed == 0:
        return list(names)
    if seed < 0:
        raise ConfigError(f"fit-forecast seed {seed}: expected a non-negative integer")
    rng = np.random.default_rng(seed)
    out: list[str] = []
    for fam in dict.fromkeys(families):
        members = [n for n, f in zip(names, families, strict=True) if f == fam]
        out += [members[int(i)] for i in rng.integers(0, len(members), len(members))]
    return out


def fit_forecast(cfg: ForecastFitConfig, output: str | Path,
                 progress: Callable[[str], None] | None = print, seed: int = 0,
                 overwrite: bool = False) -> ForecastFit:
    """Fit every candidate on the training split (``seed`` >= 1: a bootstrap resample of it),
    choose on validation, write the outputs (module docstring) into the folder ``output``: one
    that holds an earlier fit only with ``overwrite``, never one holding another command's
    output (checked before the fit; :mod:`washout_gym.train.common.output_folder`)."""
    from washout_gym.envs.config.env import load_env_config
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.envs.scenarios.bank import ScenarioBank

    t0 = time.perf_counter()
    say = progress or (lambda _s: None)
    env = load_env_config(cfg.env)
    check_output_folder(output, "forecast", overwrite=overwrite)
    dt, g = float(env.sim.dt), float(env.sim.g)
    lib = ScenarioLibrary.from_config(env.scenario_config)
    names = {s: lib.names(s) for s in FIT_SPLITS}
    for s in FIT_SPLITS:
        if not names[s]:
            raise ConfigError(f"{cfg.env}: the scenario library {env.scenario_config} has no "
                              f"{s!r} scenarios to fit a forecast on")
    bank = ScenarioBank(env.scenario_config, dt)
    bank.ensure(names["train"] + names["validation"])
    fit_names = resample_names(names["train"], [lib.entry(n).family for n in names["train"]],
                               seed)
    train = _Data(bank, lib, fit_names, g)
    valid = _Data(bank, lib, names["validation"], g)
    say(f"fit-forecast: {len(set(train.names))} training scenarios ({train.n_families} "
        f"families{f'; bootstrap resample, seed {seed}' if seed else ''}), "
        f"{len(valid.names)} validation scenarios")
    scale = _scale(train)
    decay = {f"decay_{tau:g}s": decay_error(valid, scale, cfg.knots, cfg.knot_steps, dt,
                                            cfg.stride_steps, tau) for tau in DECAY_BASELINES_S}
    best: tuple[Candidate, CueForecaster] | None = None
    rows: list[Candidate] = []
    hold: tuple[float, float] = (math.nan, math.nan)
    for lags, lag_steps in itertools.product(cfg.lags, cfg.lag_steps):
        probe = CueForecaster(dt, lags, lag_steps, cfg.knots, cfg.knot_steps, scale,
                              np.zeros((6 * lags + 1, 6 * cfg.knots)))
        xtx, xty, _ = _normal_equations(probe, train, cfg)
        for ridge in cfg.ridge:
            reg = np.full(len(xtx), ridge)
            reg[-1] = 0.0                                   # the constant is not shrunk
            weight = np.asarray(np.linalg.solve(xtx + np.diag(reg), xty), dtype=np.float64)
            fc = CueForecaster(dt, lags, lag_steps, cfg.knots, cfg.knot_steps, scale, weight)
            e_train, h_train = forecast_error(fc, train, cfg.stride_steps)
            e_valid, h_valid = forecast_error(fc, valid, cfg.stride_steps)
            hold = (h_train, h_valid)
            row = Candidate(lags, lag_steps, ridge, e_train, e_valid, 1.0 - e_valid / h_valid)
            rows.append(row)
            say(f"  lags {lags:3d} x {lag_steps:3d} steps, ridge {ridge:g}: error train "
                f"{e_train:.4f}, validation {e_valid:.4f} (hold {h_valid:.4f}; skill "
                f"{1.0 - e_valid / h_valid:+.3f})")
            if best is None or e_valid < best[0].validation_error:
                best = (row, fc)
    assert best is not None
    pick, chosen = best
    folder = Path(output)
    record = {"config": {k: (list(v) if isinstance(v, tuple) else v)
                         for k, v in asdict(cfg).items() if k != "mpc"} | {"mpc": dict(cfg.mpc)},
              "seed": seed, "train_scenarios": len(train.names),
              "train_distinct_scenarios": len(set(train.names)),
              "train_families": train.n_families,
              "train_digest": train.digest(), "validation_scenarios": len(valid.names),
              "validation_digest": valid.digest(), "train_names": train.names,
              "validation_names": valid.names, "chosen_on": "validation",
              "ridge": pick.ridge, "train_error": pick.train_error,
              "validation_error": pick.validation_error, "hold_train_error": hold[0],
              "hold_validation_error": hold[1],
              **{f"{k}_validation_error": v for k, v in decay.items()}}
    forecaster = CueForecaster(dt, chosen.lags, chosen.lag_steps, chosen.knots,
                               chosen.knot_steps, scale, chosen.weight, record,
                               name=f"forecast_{chosen.lags}x{chosen.lag_steps}"
                               + (f"_s{seed}" if seed else ""))
    say("  baselines on validation: hold " + f"{hold[1]:.4f}, " +
        ", ".join(f"{k.replace('_', ' ')} {v:.4f}" for k, v in decay.items()))
    _write(folder, forecaster, rows, cfg)
    return ForecastFit(forecaster, tuple(rows), hold[0], hold[1], folder,
                       time.perf_counter() - t0)


def _scale(data: _Data) -> Array:
    """Per channel, the standard deviation of the training cue (at least 1e-6)."""
    allw = np.concatenate(data.cues)
    return np.maximum(allw.std(axis=0), 1e-6)


def _normal_equations(fc: CueForecaster, data: _Data,
                      cfg: ForecastFitConfig) -> tuple[Array, Array, float]:
    """``(XᵀWX, XᵀWY, total weight)`` of the weighted least-squares problem."""
    p, q = 6 * fc.lags + 1, 6 * fc.knots
    xtx, xty, total = np.zeros((p, p)), np.zeros((p, q)), 0.0
    for cue, wt in zip(data.cues, data.sample_weights(cfg.stride_steps), strict=True):
        past, change, _ = design(cue, fc.lags, fc.lag_steps, fc.knots, fc.knot_steps,
                                 cfg.stride_steps)
        x = fc.features(past)
        y = (change / fc.scale).reshape(len(x), q)
        xtx += wt * (x.T @ x)
        xty += wt * (x.T @ y)
        total += wt * len(x)
    return xtx, xty, total


def forecast_error(fc: CueForecaster, data: Any, stride: int) -> tuple[float, float]:
    """``(error, hold's error)`` of ``fc`` on the scenarios of ``data``: the family-weighted
    mean square of the normalised forecast error over knots and channels (module docstring)."""
    err = hold = 0.0
    for cue, wt in zip(data.cues, data.sample_weights(stride), strict=True):
        past, change, _ = design(cue, fc.lags, fc.lag_steps, fc.knots, fc.knot_steps, stride)
        pred = fc.knot_values(past) - past[:, 0:1, :]
        err += wt * float(np.sum(((pred - change) / fc.scale) ** 2)) / (6 * fc.knots)
        hold += wt * float(np.sum((change / fc.scale) ** 2)) / (6 * fc.knots)
    return err, hold


def decay_error(data: Any, scale: Array, knots: int, knot_steps: int, dt: float, stride: int,
                tau: float) -> float:
    """The error of ``prediction: decay`` with time constant ``tau`` [s] (the present sample
    decaying toward 0, i.e. upright 1 g and no rate), measured as :func:`forecast_error`
    measures a forecaster's: each channel divided by ``scale`` ``(6,)`` [m/s² (3), rad/s
    (3)]."""
    err = 0.0
    factor = np.exp(-knot_steps * dt * (np.arange(knots) + 1.0) / tau) - 1.0
    for cue, wt in zip(data.cues, data.sample_weights(stride), strict=True):
        past, change, _ = design(cue, 1, 1, knots, knot_steps, stride)
        pred = past[:, 0:1, :] * factor[None, :, None]
        err += wt * float(np.sum(((pred - change) / scale) ** 2)) / (6 * knots)
    return err


def _write(folder: Path, fc: CueForecaster, rows: list[Candidate],
           cfg: ForecastFitConfig) -> None:
    import yaml

    from washout_gym.envs.util.io import atomic_write_text

    folder.mkdir(parents=True, exist_ok=True)
    fc.save(folder / "forecaster.json")
    settings = {"description": f"causal MPC with the learned cue forecast {fc.name} "
                               f"(washout-gym fit-forecast; chosen on validation)",
                **dict(cfg.mpc), "prediction": "learned", "forecaster": "forecaster.json"}
    atomic_write_text(folder / "mpc.yaml", yaml.safe_dump(settings, sort_keys=False))
    adaptive = {"description": f"causal MPC with the learned cue forecast {fc.name}, an "
                               f"autoregressive model of the flight's own past and the present "
                               f"sample decaying, combined by their recent errors",
                "decay_time_s": ADAPTIVE_DECAY_S, **dict(cfg.mpc), "prediction": "adaptive",
                "forecaster": "forecaster.json"}
    atomic_write_text(folder / "adaptive.yaml", yaml.safe_dump(adaptive, sort_keys=False))
    lines = ["lags,lag_steps,ridge,train_error,validation_error,validation_skill"]
    lines += [f"{c.lags},{c.lag_steps},{c.ridge:g},{c.train_error:.6f},"
              f"{c.validation_error:.6f},{c.validation_skill:.6f}" for c in rows]
    atomic_write_text(folder / "fit.csv", "\n".join(lines) + "\n")


__all__ = ["FIT_SPLITS", "Candidate", "ForecastFit", "ForecastFitConfig", "design",
           "resample_names",
           "fit_forecast", "forecast_error"]
