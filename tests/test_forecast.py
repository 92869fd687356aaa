"""The learned cue forecast of the causal MPC (agents/forecast.py, train/tuning/forecast.py;
docs/physics.md §9.8): the map and its path, what a fit recovers, causality inside the MPC,
the files and their errors, the settings that fly it, and the fit command on the library."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from washout_gym.agents import load_agent
from washout_gym.agents.forecast import (
    AdaptiveSettings,
    CueForecaster,
    adaptive_knots,
    adaptive_reach,
)
from washout_gym.agents.mpc import MPCAgent, MPCSettings
from washout_gym.envs.util.errors import CheckpointError, ConfigError
from washout_gym.envs.washout_env import WashoutTuningEnv
from washout_gym.train.tuning.forecast import (
    ForecastFitConfig,
    _normal_equations,
    decay_error,
    design,
    fit_forecast,
    forecast_error,
    resample_names,
)

G = 9.80665


def _zero(lags: int = 4, lag_steps: int = 10, knots: int = 5, knot_steps: int = 10,
          dt: float = 0.01) -> CueForecaster:
    return CueForecaster(dt, lags, lag_steps, knots, knot_steps, np.ones(6),
                         np.zeros((6 * lags + 1, 6 * knots)))


class _Sines:
    """A duck-typed fit data set: sinusoids of a few frequencies on every channel."""

    def __init__(self, freqs: list[float], n: int = 3000, dt: float = 0.01) -> None:
        t = np.arange(n) * dt
        self.cues = [np.stack([0.5 * (c + 1) * np.sin(2 * np.pi * f * t + c) for c in range(6)],
                              axis=1) for f in freqs]

    def sample_weights(self, stride: int) -> list[float]:
        return [1.0] * len(self.cues)


def _fit(fc: CueForecaster, data: _Sines, ridge: float) -> CueForecaster:
    cfg = ForecastFitConfig(knots=fc.knots, knot_steps=fc.knot_steps, stride_steps=10)
    xtx, xty, _ = _normal_equations(fc, data, cfg)
    reg = np.full(len(xtx), ridge * np.trace(xtx) / len(xtx))
    reg[-1] = 0.0
    return CueForecaster(fc.dt, fc.lags, fc.lag_steps, fc.knots, fc.knot_steps, fc.scale,
                         np.linalg.solve(xtx + np.diag(reg), xty))


def test_zero_weights_hold_the_present_and_the_path_interpolates() -> None:
    fc = _zero()
    past = np.arange(24, dtype=float).reshape(4, 6)
    assert np.array_equal(fc.knot_values(past), np.repeat(past[:1], 5, axis=0))
    w = np.zeros((25, 30))
    w[-1] = 1.0
    one = CueForecaster(0.01, 4, 10, 5, 10, np.ones(6), w)       # the constant: +1 everywhere
    path = one.path(np.zeros((4, 6)), 70)
    assert path[0].tolist() == [0.0] * 6                           # the present first
    assert np.allclose(path[5], 0.5) and np.allclose(path[10:], 1.0)   # linear, then held


def test_design_reads_only_the_past_and_holds_the_ends() -> None:
    cue = np.arange(50, dtype=float)[:, None] * np.ones((1, 6))
    past, change, ks = design(cue, lags=3, lag_steps=10, knots=2, knot_steps=10, stride=20)
    assert ks.tolist() == [0, 20, 40]
    assert past[1, :, 0].tolist() == [20.0, 10.0, 0.0]
    assert past[0, :, 0].tolist() == [0.0, 0.0, 0.0]                 # before row 0: row 0
    assert change[2, :, 0].tolist() == [9.0, 9.0]                    # past the end: the last row


def test_a_fit_on_sinusoids_forecasts_an_unseen_one_far_better_than_hold() -> None:
    fc = _zero(lags=8, lag_steps=10, knots=10, knot_steps=10)
    fitted = _fit(fc, _Sines([0.2, 0.35, 0.5, 0.7]), ridge=1e-6)
    unseen = _Sines([0.42])
    err, hold = forecast_error(fitted, unseen, stride=10)
    assert err < 0.05 * hold, (err, hold)


def test_decay_baseline_known_answer() -> None:
    class Const:
        cues = [np.full((100, 6), 2.0)]                # a held cue: its change is 0

        def sample_weights(self, stride: int) -> list[float]:
            return [1.0 / len(range(0, 100, stride))]

    f = np.exp(-np.array([0.1, 0.2]) / 1.0) - 1.0     # the decay's change at the two knots
    want = float(np.mean((2.0 * f / 4.0) ** 2))         # scale 4 on every channel
    got = decay_error(Const(), np.full(6, 4.0), knots=2, knot_steps=10, dt=0.01, stride=10,
                      tau=1.0)
    assert got == pytest.approx(want, rel=1e-12)


def test_the_learned_mpc_never_reads_the_future(tmp_path) -> None:
    rng = np.random.default_rng(3)
    fc = CueForecaster(0.01, 4, 10, 5, 10, np.ones(6), rng.normal(size=(25, 30)) * 0.1)
    fc.save(tmp_path / "f.json")
    (tmp_path / "mpc.yaml").write_text("prediction: learned\nforecaster: f.json\n")
    agent = load_agent(f"mpc:{tmp_path / 'mpc.yaml'}")
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]},
                           motion_command={"mode": "direct"})
    env.reset(seed=0, options={"scenario": "steps-surge-s0"})
    agent.attach(env.batch)
    data = rng.normal(size=(60, 6))
    data[:, 2] -= G
    w = agent._aircraft_cue(data, 0, 30, 60, 300)
    data[31:] = np.nan                                 # the future (row 30 is "now")
    again = agent._aircraft_cue(data, 0, 30, 60, 300)
    assert np.isfinite(again).all() and np.array_equal(w, again)
    past = data[[30, 20, 10, 0]].copy()
    past[:, 2] += G
    assert np.allclose(w, fc.path(past, 300), rtol=1e-12, atol=1e-12)


def test_adaptive_reads_only_the_past_and_learns_an_unseen_sinusoid() -> None:
    fc = _zero(lags=4, lag_steps=10, knots=30, knot_steps=10)
    s = AdaptiveSettings(ar_order=4, ar_window_s=10.0, combine_window_s=3.0, decay_time_s=3.0)
    t = np.arange(3000) * 0.01
    cue = np.stack([np.sin(2 * np.pi * 0.37 * t + c) for c in range(6)], axis=1)
    k = 2000
    knots = adaptive_knots(fc, cue[:k + 1], k, s)
    truth = cue[k + 10 * (np.arange(30) + 1)]
    hold = np.repeat(cue[k:k + 1], 30, axis=0)
    assert np.abs(knots - truth).max() < 0.1 * np.abs(hold - truth).max()
    again = cue.copy()
    again[k + 1:] = np.nan                              # the future
    assert np.array_equal(adaptive_knots(fc, again, k, s), knots)
    # before any forecast has come true: the learned forecaster alone (here: hold)
    assert np.array_equal(adaptive_knots(fc, cue[:1], 0, s), np.repeat(cue[:1], 30, axis=0))


def test_the_adaptive_mpc_never_reads_the_future(tmp_path) -> None:
    rng = np.random.default_rng(5)
    CueForecaster(0.01, 4, 10, 30, 10, np.ones(6),
                  rng.normal(size=(25, 180)) * 0.05).save(tmp_path / "f.json")
    (tmp_path / "mpc.yaml").write_text("prediction: adaptive\nforecaster: f.json\n"
                                       "ar_order: 3\nar_window_s: 4\n")
    agent = load_agent(f"mpc:{tmp_path / 'mpc.yaml'}")
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]},
                           motion_command={"mode": "direct"})
    env.reset(seed=0, options={"scenario": "steps-surge-s0"})
    agent.attach(env.batch)
    t = np.arange(3000) * 0.01
    data = np.stack([np.sin(0.7 * t + c) for c in range(6)], axis=1) + \
        0.01 * rng.normal(size=(3000, 6))
    data[:, 2] -= G
    for k in (0, 35, adaptive_reach(agent.forecaster, agent.adaptive) + 7):  # cut: the rows read
        w = agent._aircraft_cue(data, 0, k, 3000, 300)
        cut = data.copy()
        cut[k + 1:] = np.nan                           # the future
        again = agent._aircraft_cue(cut, 0, k, 3000, 300)
        assert np.isfinite(again).all() and np.array_equal(w, again), k
        cue = data[:k + 1].copy()                      # the whole past, not cut to the reach
        cue[:, 2] += G
        fc = agent.forecaster
        whole = fc.path(fc.history(cue, k), 300, adaptive_knots(fc, cue, k, agent.adaptive))
        assert np.allclose(w, whole, rtol=1e-12, atol=1e-12), k


def test_a_zero_forecaster_flies_as_prediction_hold(tmp_path) -> None:
    _zero().save(tmp_path / "f.json")
    learned = MPCAgent(settings=MPCSettings(prediction="learned",
                                            forecaster=str(tmp_path / "f.json")))
    hold = MPCAgent(settings=MPCSettings(prediction="hold"))
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]},
                           motion_command={"mode": "direct"})
    env.reset(seed=0, options={"scenario": "steps-surge-s0"})
    for a in (learned, hold):
        a.attach(env.batch)
    data = np.random.default_rng(0).normal(size=(80, 6))
    assert np.allclose(learned._aircraft_cue(data, 0, 40, 80, 300),
                       hold._aircraft_cue(data, 0, 40, 80, 300), rtol=1e-12, atol=1e-12)


def _refused(path, cases: list[tuple[str, str]], read) -> None:  # type: ignore[no-untyped-def]
    """Each ``(text, match)``: ``text`` written to ``path``, ``read(path)`` raises a
    ConfigError matching ``match``."""
    for text, match in cases:
        path.write_text(text)
        with pytest.raises(ConfigError, match=match):
            read(path)


def test_settings_files_and_their_errors(tmp_path) -> None:
    _zero().save(tmp_path / "f.json")
    p = tmp_path / "mpc.yaml"
    _refused(p, [("prediction: learned\n", "forecaster"),
                 ("prediction: decay\nforecaster: f.json\n", "only by them"),
                 ("prediction: learned\nforecaster: missing.json\n", "missing.json")],
             lambda q: load_agent(f"mpc:{q}"))
    p.write_text("prediction: learned\nforecaster: f.json\n")
    agent = load_agent(f"mpc:{p}")
    (tmp_path / "copy").mkdir()
    agent.save(tmp_path / "copy" / "again.yaml")               # the path relative to the file
    text = (tmp_path / "copy" / "again.yaml").read_text()
    assert "forecaster: ../f.json" in text
    again = load_agent(f"mpc:{tmp_path / 'copy' / 'again.yaml'}")
    assert isinstance(again, MPCAgent) and again.forecaster is not None
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]}, sim={"dt": 0.005},
                           decision_interval=0.1, motion_command={"mode": "direct"})
    env.reset(seed=0, options={"scenario": "steps-surge-s0"})
    with pytest.raises(CheckpointError, match="sim step"):
        again.attach(env.batch)


@pytest.mark.parametrize(("edit", "match"), [
    (lambda d: d.update(format="washout-gym/agent"), "not a forecaster file"),
    (lambda d: d.update(weight=[[0.0]]), "weight must be 25 x 30"),
    (lambda d: d["weight"][3].__setitem__(2, math.nan), "NaN is not a JSON number"),
    (lambda d: d.update(scale=[1, 1, 1, 1, 1, -1]), "scale"),
    (lambda d: d.update(lags=0), "lags must be a positive integer"),
    (lambda d: d.update(extra=1), "unknown keys"),
    (lambda d: d.pop("dt"), "missing keys"),
])
def test_malformed_forecaster_files_name_what_is_wrong(tmp_path, edit, match) -> None:
    d = _zero().to_json()
    edit(d)
    p = tmp_path / "f.json"
    p.write_text(json.dumps(d))
    with pytest.raises(CheckpointError, match=match):
        CueForecaster.load(p)


def test_seeds_resample_within_families() -> None:
    names = ["a1", "a2", "a3", "b1", "b2"]
    fams = ["a", "a", "a", "b", "b"]
    assert resample_names(names, fams, 0) == names
    one = resample_names(names, fams, 1)
    assert one == resample_names(names, fams, 1)               # reproducible
    assert [n[0] for n in one] == ["a", "a", "a", "b", "b"]      # each family keeps its size
    assert any(resample_names(names, fams, s) != names for s in range(1, 6))
    with pytest.raises(ConfigError, match="seed"):
        resample_names(names, fams, -1)


def test_adaptive_settings_are_checked_and_a_flight_at_rest_is_forecast_at_rest(
        tmp_path) -> None:
    with pytest.raises(ConfigError, match="ar_ridge"):
        AdaptiveSettings(ar_ridge=0.0)
    with pytest.raises(ConfigError, match="ar_order"):
        AdaptiveSettings(ar_order=0)
    _zero().save(tmp_path / "f.json")
    (tmp_path / "mpc.yaml").write_text("prediction: adaptive\nforecaster: f.json\n"
                                       "ar_ridge: 0\n")
    with pytest.raises(ConfigError, match="ar_ridge"):
        load_agent(f"mpc:{tmp_path / 'mpc.yaml'}")
    rest = np.zeros((3000, 6))
    knots = adaptive_knots(_zero(knots=30), rest, 2999, AdaptiveSettings())
    assert np.array_equal(knots, np.zeros((30, 6)))


def test_fit_config_is_read_strictly(tmp_path) -> None:
    _refused(tmp_path / "fit.yaml",
             [("lags: [0]\n", "lags"), ("ridge: [-1]\n", "ridge"),
              ("mpc: {prediction: hold}\n", "prediction"), ("knot: 3\n", "unknown key"),
              ("mpc: {horizon: 2}\n", "mpc.horizon"),      # the MPC's keys, checked at once
              ("mpc: {ar_ridge: 0}\n", "mpc.ar_ridge")],
             ForecastFitConfig.read)


def test_fit_on_the_library_beats_hold_on_validation_and_writes_a_flyable_agent(
        tmp_path) -> None:
    cfg_path = tmp_path / "fit.yaml"
    cfg_path.write_text("lags: [3]\nlag_steps: [10]\nknots: 5\nknot_steps: 20\n"
                        "ridge: [0.01, 1.0]\nstride_steps: 50\nmpc: {horizon_s: 1.0}\n")
    res = fit_forecast(ForecastFitConfig.read(cfg_path), tmp_path / "out", progress=None)
    assert len(res.candidates) == 2
    best = min(c.validation_error for c in res.candidates)
    assert res.forecaster.fit["validation_error"] == best
    assert best < res.hold_validation_error
    assert res.forecaster.fit["chosen_on"] == "validation"
    rows = (tmp_path / "out" / "fit.csv").read_text().splitlines()
    assert rows[0].startswith("lags,lag_steps,ridge") and len(rows) == 3
    agent = load_agent(f"mpc:{tmp_path / 'out' / 'mpc.yaml'}")
    assert isinstance(agent, MPCAgent) and agent.settings.horizon_s == 1.0
    assert agent.forecaster is not None and agent.forecaster.knots == 5
    ad = load_agent(f"mpc:{tmp_path / 'out' / 'adaptive.yaml'}")
    assert isinstance(ad, MPCAgent) and ad.settings.prediction == "adaptive"
    assert ad.settings.decay_time_s == 3.0 and ad.settings.horizon_s == 1.0


def test_fit_forecast_into_an_earlier_fit_or_a_tuning_is_refused(tmp_path, capsys) -> None:
    # before: a fit replaced the forecaster.json, mpc.yaml, adaptive.yaml and fit.csv an
    # earlier fit had left in --output without a word; refused now before the fit runs
    from washout_gym.train.commands.cli import main

    earlier = tmp_path / "fit"
    earlier.mkdir()
    (earlier / "forecaster.json").write_text("{}")
    assert main(["fit-forecast", "--output", str(earlier), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "already holds a forecast fit (forecaster.json)" in err and "--overwrite" in err
    assert sorted(f.name for f in earlier.iterdir() if f.name != ".lock") == \
        ["forecaster.json"]
    tuned = tmp_path / "tuned"
    tuned.mkdir()
    (tuned / "best.json").write_text("{}")
    assert main(["fit-forecast", "--output", str(tuned), "--overwrite", "--no-progress"]) == 2
    assert "holds a static tuning (best.json" in capsys.readouterr().err
    assert sorted(f.name for f in tuned.iterdir() if f.name != ".lock") == ["best.json"]
