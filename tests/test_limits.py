"""The limit-use penalty (envs/limits.py): one definition shared by the reward, the tuner, the
oracle and the context fit; the static Pareto front (tune --front); limit use and the
comparison at matched use in the report (train/evaluation/limit_use.py)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from washout_gym.agents import StaticAgent
from washout_gym.envs.config.env import load_env_config
from washout_gym.envs.limits import LimitPenalty, check_limit_weight
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.evaluation import limit_use as lu
from washout_gym.train.tuning.static import (
    objective_values,
    read_tune_config,
    run_front,
    run_tuning,
)

# a take-off flown with every gain at its top: the envelope and the guard both act (80 steps)
HARD = ["trijet_md11-takeoff-s0"]
TRAIN2 = ["steps-surge-s0", "sines-roll-s0"]


def _episode(cfg: Any, action: float) -> tuple[dict[str, float], list[dict[str, float]]]:
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    env = WashoutTuningVectorEnv(1, cfg)
    env.reset(seed=0, options={"scenario": HARD})
    infos = []
    done = False
    while not done:
        _, _, term, trunc, info = env.step(np.full((1, len(cfg.action)), action, np.float32))
        infos.append({k: float(np.asarray(v)[0]) for k, v in info.items()
                      if k.startswith("reward_")})
        done = bool(term[0] or trunc[0])
    return env.batch.episode_metrics(0), infos


def test_reward_limit_terms_are_the_penalty() -> None:
    """The episode mean of the reward's three limit terms is minus limit_weight x L, the
    penalty the tuner and the report compute from the episode's counts."""
    for weight in (1.0, 3.0):
        cfg = load_env_config("env/spms.yaml", max_episode_steps=80,
                              reward={"limit_weight": weight},
                              scenarios={"names": HARD})
        m, infos = _episode(cfg, 1.0)
        assert m["envelope_hits"] > 0 and m["guard_activations"] > 0
        terms = sum(i["reward_envelope_hit"] + i["reward_guard_activation"] +
                    i["reward_stroke_violation"] for i in infos) / len(infos)
        pen = LimitPenalty.of(cfg)
        assert pen.weight == weight
        want = -float(pen.cost_of(m, cfg.substeps))
        assert terms == pytest.approx(want, rel=1e-12)
    # the default keeps today's reward: weight 1, the config's own three weights
    base = load_env_config("env/spms.yaml")
    assert LimitPenalty.of(base) == LimitPenalty(0.1, 1.0, 20.0, 1.0)


def test_limit_weight_is_validated() -> None:
    for bad in (-1.0, math.nan, math.inf, True, "big", 1e9):
        with pytest.raises(ConfigError, match="limit_weight"):
            load_env_config("env/spms.yaml", reward={"limit_weight": bad})
        with pytest.raises(ConfigError):
            check_limit_weight(bad, "x")
    with pytest.raises(ConfigError, match="limit_weight"):
        read_tune_config({"env": {"config": "env/spms_static.yaml"}, "budget": 4,
                          "output": "x", "limit_weight": -2})
    with pytest.raises(ConfigError, match="objective 'return'"):
        read_tune_config({"env": {"config": "env/spms_static.yaml"}, "budget": 4,
                          "output": "x", "limit_weight": 2})
    with pytest.raises(ConfigError, match="front.weights"):
        read_tune_config({"env": {"config": "env/spms_static.yaml"}, "budget": 4,
                          "output": "x", "front": {"weights": [1, -3]}})
    with pytest.raises(ConfigError, match="unknown key"):
        read_tune_config({"env": {"config": "env/spms_static.yaml"}, "budget": 4,
                          "output": "x", "front": {"weights": [1], "budgett": 3}})
    from washout_gym.train.learning.context import ContextFitConfig
    from washout_gym.train.tuning.oracle import OracleConfig

    with pytest.raises(ConfigError, match="limit_weight"):
        ContextFitConfig(bank="b.json", limit_weight=-1.0)
    with pytest.raises(ConfigError, match="limit_weight"):
        OracleConfig(limit_weight=math.nan)
    cfg = read_tune_config({"env": {"config": "env/spms_static.yaml"}, "budget": 4,
                            "output": "x", "objective": "headline",
                            "front": {"weights": [3, 1, 3]}}, front=None)
    assert cfg.front.weights == (1.0, 3.0) and cfg.limit_weight == 0.0


def test_objective_adds_the_macro_mean_penalty() -> None:
    err = np.array([[0.5, 1.0, 2.0]])
    ref = np.array([1.0, 1.0, 1.0])
    fam = ["a", "a", "b"]
    stats = {"perceived_error_rms": err, "stroke_violations": np.zeros((1, 3)),
             "envelope_hits": np.array([[10.0, 0.0, 0.0]]),
             "guard_activations": np.array([[0.0, 20.0, 40.0]]),
             "steps": np.array([[100.0, 100.0, 200.0]])}
    plain = objective_values("headline", stats, ref, fam)
    assert objective_values("headline", stats, ref, fam, LimitPenalty(weight=0.0)) == plain
    pen = objective_values("headline", stats, ref, fam, LimitPenalty(weight=2.0))
    # L per scenario: 0.1 * 10/100, 20/100, 40/200 -> family a: (0.01 + 0.2) / 2, b: 0.2
    use = ((0.01 + 0.2) / 2 + 0.2) / 2
    assert pen[0] == pytest.approx(plain[0] + 2.0 * use, rel=1e-12)
    # the report's per-episode use is the same function
    cfg = load_env_config("env/spms_static.yaml")
    row = {k: float(v[0, 1]) for k, v in stats.items()}
    row["agent"] = "x"
    assert lu.episode_limits(row, cfg)["limit_use"] == pytest.approx(0.2, rel=1e-12)


def _static_env(names: list[str]) -> dict[str, Any]:
    return {"config": "env/spms_static.yaml",
            "overrides": {"scenarios": {"names": names}, "max_episode_steps": 40}}


def test_tiny_front(tmp_path: Path) -> None:
    """A front over two weights: every point a static agent file with its weight; the point
    at the config's weight is the start vector itself; each tuned point does at least as well
    as the start on its own penalised objective."""
    base = {"env": _static_env(TRAIN2), "objective": "headline", "budget": 5,
            "population": 2, "output": str(tmp_path / "t"),
            "front": {"weights": [0, 4, 40], "budget": 5, "sigma0": 0.2}}
    cfg = read_tune_config(base)
    start = run_tuning(cfg, progress=False).agent_path
    res = run_front(cfg, start=start, progress=False)
    out = tmp_path / "t" / "front"
    assert [p["weight"] for p in res.points] == [0.0, 4.0, 40.0]
    assert (out / "w0.json").read_bytes() == Path(start).read_bytes()
    first = res.points[0]
    for p in res.points[1:]:
        a = StaticAgent.load(out / p["agent"])
        assert a.name == f"front_w{p['weight']:g}" and a.extra["limit_weight"] == p["weight"]
        assert a.extra["tuner"]["start"]["limit_weight"] == 0.0
        own = first["headline_log"] + p["weight"] * first["limit_use"]
        assert p["objective"] <= own + 1e-12
        assert p["objective"] == pytest.approx(p["headline_log"] + p["weight"] * p["limit_use"],
                                               rel=1e-9)
    data = json.loads((out / "front.json").read_text())
    assert data["kind"] == "front" and len(data["points"]) == 3
    assert len(list(csv.DictReader((out / "front.csv").open()))) == 3
    # a start tuned for another objective is refused
    other = read_tune_config({**base, "limit_weight": 1.0})
    with pytest.raises(ConfigError, match="limit_weight"):
        run_front(other, start=start, progress=False)


def test_front_line_and_interpolation() -> None:
    use = np.array([0.04, 0.02, 0.03, 0.01])
    h = np.array([-0.40, -0.30, -0.25, -0.10])   # the point at 0.03 is dominated
    line = lu.front_line(use, h)
    assert list(line) == [3, 1, 0]
    assert lu.front_at(use[line], h[line], 0.03) == pytest.approx(-0.35)
    assert lu.front_at(use[line], h[line], 0.5) == pytest.approx(-0.40)
    assert math.isnan(lu.front_at(use[line], h[line], 0.005))


def _rows(agent: str, err: float, guard_share: float) -> list[dict[str, Any]]:
    out = []
    for i, (scen, fam) in enumerate([("a1", "A"), ("a2", "A"), ("b1", "B"), ("b2", "B"),
                                     ("b3", "B")]):
        n = 1000.0 + 100 * i
        out.append({"agent": agent, "scenario": scen, "family": fam, "seed": 0,
                    "perceived_error_rms": err, "steps": n, "envelope_hits": 0.0,
                    "guard_activations": guard_share * n, "stroke_violations": 0.0})
    return out


def test_matched_use_known_answer() -> None:
    cfg = load_env_config("env/spms.yaml")
    rows = {"reference": _rows("reference", 1.0, 0.01),
            "tuned": _rows("tuned", math.exp(-0.4), 0.04),
            "front_w5": _rows("front_w5", math.exp(-0.3), 0.02),
            "learner": _rows("learner", math.exp(-0.38), 0.03),
            "frugal": _rows("frugal", math.exp(-0.1), 0.001)}
    role = {"reference": "reference", "tuned": "tuned", "front_w5": "static",
            "learner": "learned", "frugal": "mpc"}
    cfg_of = {a: cfg for a in rows}
    res = lu.matched_use(rows, role, list(rows), cfg_of, resamples=200)
    assert [p.agent for p in res.points] == ["tuned", "front_w5"]
    by = {c.agent: c for c in res.comparisons}
    assert set(by) == {"learner", "frugal"}          # any non-anchor, non-front row
    c = by["learner"]
    assert c.limit_use.value == pytest.approx(0.03, rel=1e-12)
    assert c.front_headline.value == pytest.approx(math.expm1(-0.35), rel=1e-9)
    want = 100 * (math.exp(-0.38) - math.exp(-0.35))
    assert c.difference_points.value == pytest.approx(want, rel=1e-9)
    assert c.difference_points.low == pytest.approx(want, rel=1e-9)  # no spread at all
    assert c.guarded_ratio_to_tuned.value == pytest.approx(0.75, rel=1e-12)
    assert math.isnan(by["frugal"].difference_points.value)         # below the front's use
    # against the front's best point (tuned here, at any use): defined for both
    best = 100 * (math.exp(-0.1) - math.exp(-0.4))
    assert by["frugal"].best_difference_points.value == pytest.approx(best, rel=1e-9)
    assert by["frugal"].best_difference_points.low == pytest.approx(best, rel=1e-9)
    assert by["learner"].best_difference_points.value == pytest.approx(
        100 * (math.exp(-0.38) - math.exp(-0.4)), rel=1e-9)
    s = lu.summarize_limits("learner", rows["learner"], cfg_of, resamples=200)
    assert s.metrics["guarded_steps_per_min"].value == pytest.approx(
        0.03 * 60 / cfg.sim.dt, rel=1e-12)
    assert set(s.per_family) == {"A", "B"}


def test_report_has_limit_use_and_the_front(tmp_path: Path) -> None:
    from washout_gym.train.evaluation import report
    from washout_gym.train.evaluation.evaluation import evaluate

    spec = EnvSpec("env/spms.yaml", {"max_episode_steps": 30})
    names = tuple(p.name for p in spec.build().action)
    static = EnvSpec("env/spms_static.yaml").to_dict()
    for n, v in (("tuned", 0.6), ("front_w3", 0.1), ("vec", 0.3)):
        StaticAgent(np.full(len(names), v), names, name=n,
                    env_spec=static).save(tmp_path / f"{n}.json")
    res = evaluate([f"tuned=tuned:{tmp_path / 'tuned.json'}",
                    f"front_w3=static:{tmp_path / 'front_w3.json'}",
                    f"vec=static:{tmp_path / 'vec.json'}"], scenarios=HARD + ["sines-roll-s0"],
                   env_config=spec, plots=False, progress=False)
    report.write(res, tmp_path / "out")
    text = (tmp_path / "out" / "report.md").read_text()
    for part in ("## Limit use", "## At matched limit use", "guarded sim steps / min",
                 "front.png"):
        assert part in text, part
    summary = {r["agent"]: r for r in csv.DictReader((tmp_path / "out" / "summary.csv").open())}
    assert float(summary["tuned"]["guarded_steps_per_min"]) >= 0.0
    assert "matched_difference_points" in summary["vec"]
    assert "front_best_difference_points_low" in summary["vec"]
    fam = list(csv.DictReader((tmp_path / "out" / "families.csv").open()))
    assert "envelope_hits_per_min_low" in fam[0]
    front = list(csv.DictReader((tmp_path / "out" / "front.csv").open()))
    assert {r["agent"] for r in front} == {"tuned", "front_w3"}
    assert (tmp_path / "out" / "front.png").stat().st_size > 1000


def test_experiment_evaluates_the_front(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                        ) -> None:
    import yaml

    from washout_gym.train.commands.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "tune.yaml").write_text(yaml.safe_dump({
        "env": _static_env(["steps-pitch-s0"]), "objective": "headline", "budget": 3,
        "population": 2, "output": "unused", "front": {"weights": [5], "budget": 3}}))
    scen = ["steps-pitch-s1", "omct-sway-k+1"]
    assert main(["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output",
                 "res", "--scenarios", *scen, "--no-oracle", "--no-progress",
                 "--no-plots"]) == 0
    specs = (tmp_path / "res" / "agents.txt").read_text().split()
    assert specs == ["still", "reference", "tuned=tuned:res/agents/tuned.json",
                     "front_w5=static:res/agents/front/w5.json"]
    for f in ("front.json", "front.csv", "w5.json"):
        assert (tmp_path / "res" / "agents" / "front" / f).is_file(), f
    front = {r["agent"] for r in csv.DictReader((tmp_path / "res" / "front.csv").open())}
    assert front == {"tuned", "front_w5"}
    # --skip-existing reuses the front it finds (the file is not written again)
    stamp = (tmp_path / "runs" / "tuned" / "front" / "front.json").stat().st_mtime_ns
    assert main(["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output",
                 "res2", "--scenarios", *scen, "--no-oracle", "--no-progress", "--no-plots",
                 "--skip-existing"]) == 0
    assert (tmp_path / "runs" / "tuned" / "front" / "front.json").stat().st_mtime_ns == stamp
    assert (tmp_path / "res2" / "agents" / "front" / "w5.json").is_file()


def test_oracle_key_and_context_costs_take_the_penalty() -> None:
    """The error-only oracle keeps its cache keys; a penalised one has others. The context
    fit's cost of a bank vector is its log-ratio plus limit_weight x its limit use."""
    from washout_gym.train.learning.context import static_costs
    from washout_gym.train.tuning.oracle import OracleConfig, _sha, entry_key
    from washout_gym.train.tuning.static import StaticScorer

    old = {"budget": 240, "population": 8, "sigma0": 0.3, "seed": 0, "starts": ()}
    assert entry_key("e", "c", "s", OracleConfig()) == _sha(
        {"env": "e", "code": "c", "scenario": "s", "tuner": old, "objective": "headline"})
    assert entry_key("e", "c", "s", OracleConfig(limit_weight=2.0)) != \
        entry_key("e", "c", "s", OracleConfig())
    cfg = load_env_config("env/spms_static.yaml", max_episode_steps=80,
                          scenarios={"names": HARD + ["sines-roll-s0"]})
    names = HARD + ["sines-roll-s0"]
    vectors = np.array([np.full(len(cfg.action), 1.0), np.full(len(cfg.action), -0.5)])
    plain = static_costs(cfg, names, vectors)
    pen = static_costs(cfg, names, vectors, limit_weight=7.0)
    stats = StaticScorer(cfg, [n for n in names for _ in range(2)])(
        np.tile(vectors, (len(names), 1)))
    use = LimitPenalty.of(cfg).use_of(stats, 0).reshape(len(names), 2)
    assert use[0, 0] > 0
    np.testing.assert_allclose(pen, plain + 7.0 * use, rtol=1e-12, atol=1e-15)


def test_tune_front_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    from washout_gym.train.commands.cli import main

    conf = tmp_path / "tune.yaml"
    conf.write_text(yaml.safe_dump({"env": _static_env(["steps-pitch-s0"]),
                                    "objective": "headline", "budget": 3, "population": 2,
                                    "output": str(tmp_path / "t")}))
    assert main(["tune", "--config", str(conf), "--front", "2", "--front-budget", "3",
                 "--no-progress"]) == 0
    rows = list(csv.DictReader((tmp_path / "t" / "front" / "front.csv").open()))
    assert [float(r["weight"]) for r in rows] == [0.0, 2.0]   # tuned first, then the front
    assert (tmp_path / "t" / "best.json").is_file()
    assert main(["tune", "--config", str(conf), "--front", "2", "--front-budget", "1"]) == 2
    assert "--front-budget 1" in capsys.readouterr().err
