"""Evaluation: anchors and their report, the replay that reproduces the env exactly, the OMCT
analysis, agent names, and the batched runner against the single env."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from washout_gym.agents import ReferenceAgent, StaticAgent
from washout_gym.agents.base import Agent
from washout_gym.envs.config.env import load_env_config
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.evaluation import report
from washout_gym.train.evaluation.evaluation import (
    evaluate,
    replay,
    replay_metrics,
    role_of,
    run_batch,
    run_episodes,
)
from washout_gym.train.evaluation.omct import OMCTInput, omct_input, omct_response
from washout_gym.train.tuning.oracle import OracleConfig, build_oracle

SCEN = ["steps-surge-s1", "omct-pitch-k+0", "omct-roll-k+3", "dryden-light-s3"]
SPEC = EnvSpec("env/spms.yaml", {"max_episode_steps": 30})
REQUIRED = ("agent", "pooled", "role", "scenario", "family", "seed", "perceived_error_rms",
            "log_ratio", "envelope_hits", "guard_activations", "stroke_violations",
            "false_cues", "episode_return")


class Wobble(Agent):
    """A deterministic agent whose action changes every step (from the observation), so a
    replay has a real schedule to reproduce."""

    kind = "ppo"

    def _act(self, obs: Any, deterministic: bool) -> Any:
        k = self.n_actions
        return np.tanh(3.0 * obs[:, :k] + np.sin(7.0 * obs[:, k:2 * k])).astype(np.float32)

    def save(self, path: Any) -> Path:
        raise NotImplementedError

    @classmethod
    def load(cls, path: Any, name: str | None = None) -> Wobble:
        raise NotImplementedError


@pytest.fixture(scope="module")
def anchors(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("anchors")
    names = tuple(p.name for p in SPEC.build().action)
    StaticAgent(np.full(len(names), -0.3), names, name="tuned",
                env_spec=EnvSpec("env/spms_static.yaml").to_dict()).save(d / "tuned.json")
    build_oracle(SPEC, SCEN, d / "oracle.json", OracleConfig(budget=9, population=4),
                 progress=False)
    return d / "tuned.json", d / "oracle.json"


def test_anchor_report(anchors: tuple[Path, Path], tmp_path: Path) -> None:
    tuned, oracle = anchors
    res = evaluate(["still", f"tuned:{tuned}", f"oracle:{oracle}"], scenarios=SCEN,
                   seeds=[0, 1], env_config=SPEC, progress=False)
    assert [a.name for a in res.agents] == ["reference", "still", "tuned", "oracle"]
    assert not res.notes
    out = report.write(res, tmp_path / "out")
    rows = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert len(rows) == 4 * len(SCEN) * 2
    assert set(REQUIRED) <= set(rows[0])
    assert {r["role"] for r in rows} == {"reference", "still", "tuned", "oracle"}
    fam = {r["scenario"]: r["family"] for r in rows}
    assert fam["omct-pitch-k+0"] == "omct" and fam["steps-surge-s1"] == "steps"
    summary = {r["agent"]: r for r in csv.DictReader((tmp_path / "out" / "summary.csv").open())}
    # the oracle is tuned on these very episodes: never worse than the reference, and a
    # still cab is worse than it on every one
    s_or = summary["oracle"]
    assert float(s_or["headline"]) < 0 and float(s_or["headline_low"]) <= float(
        s_or["headline"]) <= float(s_or["headline_high"])
    per = {r["scenario"] + r["seed"]: float(r["log_ratio"]) for r in rows
           if r["agent"] == "oracle"}
    assert all(v <= 1e-9 for v in per.values())
    assert float(summary["tuned"]["headroom_closed_log"]) == pytest.approx(
        float(summary["tuned"]["headline_log"]) / float(s_or["headline_log"]))
    assert summary["reference"]["headline"] == "0.0"
    text = (tmp_path / "out" / "report.md").read_text()
    for part in ("## Headline", "## By scenario family", "## OMCT", "UPPER BOUND",
                 "anchor: cab still", "headroom closed"):
        assert part in text, part
    omct = list(csv.DictReader((tmp_path / "out" / "omct.csv").open()))
    assert {(r["agent"], r["channel"]) for r in omct} >= {("reference", "pitch"),
                                                          ("oracle", "roll")}
    still = [r for r in omct if r["agent"] == "still"]
    assert all(float(r["perceived_gain"]) == 0.0 and float(r["error_gain"]) ==
               pytest.approx(1.0) for r in still)
    for png in ("cues.png", "legs.png", "params_tuned.png", "params_oracle.png", "omct.png",
                "omct_error.png", "omct_cue.png"):
        assert (tmp_path / "out" / png).stat().st_size > 1000, png
    assert out["headline"].count("\n") == 1 + 4


def test_replay_reproduces_the_env_exactly() -> None:
    """The parameter schedule replayed through simulate() gives the env's episode metrics
    bit for bit, also for an agent that changes its action every step and on a scenario
    where the stroke guard acts."""
    names = ["fighter-go_around-s0", "omct-surge-k-2", "steps-heave-s1"]
    cfg = load_env_config("env/spms.yaml", scenarios={"names": names}, max_episode_steps=80)
    run = run_batch(Wobble("wobble"), cfg, names, seed=2)
    assert any(r["guard_activations"] > 0 for r in run.rows)
    traces = replay(run, range(len(names)))
    assert [t.scenario for t in traces] == names
    for tr, row in zip(traces, run.rows):
        m = replay_metrics(tr, cfg)
        for k, v in m.items():
            assert v == row[k], (tr.scenario, k, v, row[k])
        assert np.unique(tr.params, axis=0).shape[0] > 5  # a real schedule


def test_still_cab_stays_still() -> None:
    res = evaluate(["still"], scenarios=["steps-surge-s1", "omct-roll-k+0"], env_config=SPEC,
                   progress=False)
    tr = next(t for t in res.traces if t.agent == "still")
    assert np.abs(tr.pose).max() == 0.0
    assert np.abs(tr.perceived_sim).max() < 1e-12
    still = [r for r in res.rows if r["agent"] == "still"]
    assert all(r["guard_activations"] == 0 and r["envelope_hits"] == 0 for r in still)


def test_omct_response_known_answer() -> None:
    """A cab response of known gain and phase on the input channel comes out as such."""
    from types import SimpleNamespace

    w, dt = 2.0, 0.01
    t = np.arange(0.0, 20.0, dt)
    ac = np.zeros((t.size, 3))
    ac[:, 2] = -9.80665
    sim = ac.copy()
    ac[:, 0] += 1.5 * np.sin(w * t)
    sim[:, 0] += 0.6 * np.sin(w * t - np.radians(30.0))
    zeros = np.zeros_like(ac)
    pa = np.concatenate([ac - [0, 0, -9.80665], zeros], axis=1)
    ps = np.concatenate([sim - [0, 0, -9.80665], zeros], axis=1) * 0.5
    tr = SimpleNamespace(t=t, f_ac=ac, w_ac=zeros, f_sim=sim, w_sim=zeros, perceived_ac=pa,
                         perceived_sim=ps)
    r = omct_response(tr, OMCTInput("surge", w, 2, 1.5))
    assert r["cue_gain"] == pytest.approx(0.4, rel=1e-6)
    assert r["cue_phase_deg"] == pytest.approx(-30.0, abs=1e-4)
    assert r["perceived_gain"] == pytest.approx(0.2, rel=1e-6)
    err = 0.2 * np.exp(-1j * np.radians(30.0)) - 1.0
    assert r["error_gain"] == pytest.approx(abs(err), rel=1e-6)
    assert r["error_phase_deg"] == pytest.approx(np.degrees(np.angle(err)), abs=1e-4)


def test_omct_input_from_params_not_names() -> None:
    from washout_gym.envs.scenarios import default_library

    lib = default_library()
    inp = omct_input(lib.get("omct-roll-k-5").params)
    assert inp is not None and inp.channel == "roll" and inp.omega == pytest.approx(0.1)
    assert omct_input(lib.get("steps-roll-s0").params) is None
    assert omct_input({"channel": "roll", "omega_rad_s": 1.0}) is None


def test_names_and_roles() -> None:
    assert role_of("reference", "reference") == "reference"
    assert role_of("still", "still") == "still"
    assert role_of("tuned_bank", "tuned") == "tuned"
    assert role_of("mine", "static") == "static"
    assert role_of("oracle_heldout", "oracle") == "oracle"
    assert role_of("ppo_s0", "ppo") == "learned"
    with pytest.raises(ConfigError, match="must be named oracle"):
        role_of("upper", "oracle")
    with pytest.raises(ConfigError, match="reserved"):
        role_of("oracle_ppo", "ppo")
    with pytest.raises(ConfigError, match="reserved"):
        role_of("tuned_sac", "sac")


def test_pooled_seeds_in_report(tmp_path: Path) -> None:
    cfg = SPEC.build()
    names = tuple(p.name for p in cfg.action)
    specs = []
    for s, v in enumerate((-0.2, -0.25)):
        StaticAgent(np.full(len(names), v), names).save(tmp_path / f"v{s}.json")
        specs.append(f"vec_s{s}=static:{tmp_path / f'v{s}.json'}")
    res = evaluate(specs, scenarios=SCEN[:2], env_config=SPEC, plots=False, progress=False)
    assert {a.pooled for a in res.agents} == {"reference", "vec"}
    out = report.write(res, tmp_path / "out", plots=False)
    assert "vec (2 seeds)" in out["headline"]
    assert out["summaries"]["vec"].episodes == 2 * 2
    assert "## Each training seed" in (tmp_path / "out" / "report.md").read_text()


def test_batched_equals_single_env() -> None:
    from washout_gym.envs.washout_env import WashoutTuningEnv

    cfg = SPEC.build(scenarios={"names": SCEN[:2]})
    agent = StaticAgent(np.linspace(-0.4, 0.4, len(cfg.action)),
                        tuple(p.name for p in cfg.action))
    rows = run_episodes(agent, cfg, SCEN[:2], seed=3)
    for name, row in zip(SCEN, rows):
        env = WashoutTuningEnv(cfg)
        obs, _ = env.reset(seed=3, options={"scenario": name})
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(agent.predict(obs)[0])
            done = term or trunc
        em = info["episode_metrics"]
        for k in ("perceived_error_rms", "episode_return", "envelope_hits", "min_margin"):
            assert row[k] == em[k], k


def test_reference_agent_in_batch_is_a_zero() -> None:
    cfg = load_env_config("env/spms.yaml", scenarios={"names": SCEN[:1]}, max_episode_steps=3)
    rows = run_episodes(ReferenceAgent(), cfg, SCEN[:1])
    assert rows[0]["steps"] == 30 and math.isfinite(rows[0]["workspace_use"])
