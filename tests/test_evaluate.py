"""Evaluation: two agents on two scenarios give a well-formed CSV and report, and the batched
runner gives the single env's numbers."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from washout_gym.agents import ReferenceAgent, StaticAgent
from washout_gym.envs.config.env import load_env_config
from washout_gym.train.evaluation import evaluate, omct_info, run_episodes
from washout_gym.train.report import mean_ci
from washout_gym.train.run_config import EnvSpec

SCEN = ["steps-surge-s1", "omct-pitch-k+0"]
SPEC = EnvSpec("env/spms.yaml", {"max_episode_steps": 30})
REQUIRED = ("agent", "scenario", "seed", "perceived_error_rms", "envelope_hits",
            "guard_activations", "stroke_violations", "false_cues", "episode_return")


def test_two_agents_two_scenarios(tmp_path: Path) -> None:
    cfg = SPEC.build()
    names = tuple(p.name for p in cfg.action)
    StaticAgent(np.full(len(names), -0.3), names, name="tuned").save(tmp_path / "best.json")
    res = evaluate(["reference", f"tuned:{tmp_path / 'best.json'}"], scenarios=SCEN,
                   seeds=[0, 1], env_config=SPEC, output=tmp_path / "out", progress=False)
    out = tmp_path / "out"
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 2 * 2 * 2
    assert set(REQUIRED) <= set(rows[0])
    assert {r["agent"] for r in rows} == {"reference", "tuned"}
    assert all(np.isfinite(float(r["perceived_error_rms"])) for r in rows)
    omct = [r for r in rows if r["scenario"] == "omct-pitch-k+0"]
    assert all(r["omct_channel"] == "pitch" and float(r["omct_gain"]) >= 0 for r in omct)
    report = (out / "report.md").read_text()
    assert "## Headline" in report and "| reference |" in report and "| tuned |" in report
    assert "change vs reference" in report
    for png in ("cues.png", "legs.png", "params_tuned.png", "omct_reference.png"):
        assert (out / png).stat().st_size > 1000, png
    assert res["headline"].count("\n") == 3


def test_batched_equals_single_env() -> None:
    from washout_gym.envs.washout_env import WashoutTuningEnv

    cfg = SPEC.build(scenarios={"names": SCEN})
    agent = StaticAgent(np.linspace(-0.4, 0.4, len(cfg.action)),
                        tuple(p.name for p in cfg.action))
    rows = run_episodes(agent, cfg, SCEN, seed=3)
    assert isinstance(rows, list)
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
    assert isinstance(rows, list) and rows[0]["steps"] == 30


def test_helpers() -> None:
    assert omct_info("omct-roll-k-5", "omct") == ("roll", pytest.approx(0.1))
    assert omct_info("steps-roll-s0", "steps") is None
    m, h, n = mean_ci([1.0, 2.0, 3.0])
    assert (m, n) == (2.0, 3) and h == pytest.approx(4.303 * 1.0 / np.sqrt(3), rel=1e-3)
