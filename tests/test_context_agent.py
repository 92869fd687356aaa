"""The context agent (agents/context.py) and its fit (train/learning/context.py): a file is data and
is checked; the agent reads the features where the observation holds them, flies the default
during its warm-up and holds its choices; a switched-in vector scores as the static drive when
nothing switches; a tiny fit runs end to end and is evaluated like any agent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from washout_gym.agents import load_agent
from washout_gym.agents.context import ContextAgent, feature_slice
from washout_gym.envs.cue_features import N_FEATURES
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.washout_env import WashoutTuningEnv
from washout_gym.train.common.run_config import EnvSpec

NAMES = tuple(p.name for p in WashoutTuningEnv().cfg.action)


def _agent(k: int = 3, **kw: object) -> ContextAgent:
    rng = np.random.default_rng(0)
    layers = [(rng.normal(size=(8, N_FEATURES)), np.zeros(8)), (rng.normal(size=(k, 8)),
                                                                 np.zeros(k))]
    vecs = np.linspace(-0.5, 0.5, k)[:, None] * np.ones((k, 15))
    labels = ["all", *[f"c{i}" for i in range(1, k)]]
    return ContextAgent(vecs, labels, layers, NAMES, **kw)  # type: ignore[arg-type]


def test_feature_slice_is_where_the_observation_holds_the_features() -> None:
    for blocks in (None, ["aircraft_f", "action", "cue_features"]):
        kw = {} if blocks is None else {"observation": {"blocks": blocks}}
        env = WashoutTuningEnv(**kw)
        assert feature_slice(env.cfg) == env.batch.obs_map.slices["cue_features"]
    env = WashoutTuningEnv(observation={"blocks": ["aircraft_f"]})
    with pytest.raises(CheckpointError, match="no 'cue_features' block"):
        feature_slice(env.cfg)


def test_warm_up_on_the_default_then_held_choices() -> None:
    agent = _agent(default="all", warmup_steps=3, hold_steps=4, margin=0.1)
    env = WashoutTuningEnv()
    agent.bind(env.cfg)
    w_last, _ = agent.layers[-1]
    w_last[:] = 0.0                                   # logits = bias: the preference is set
    obs = np.zeros((1, env.observation_space.shape[0]), np.float32)
    state, chosen = None, []
    for t in range(12):
        agent.layers[-1] = (w_last, np.array([0.0, 0.0, 5.0]) if t < 5 else
                            np.array([0.0, 5.0, 0.0]))   # from step 5 on, vector 1 is preferred
        a, state = agent.predict(obs, state, episode_start=np.array([t == 0]))
        chosen.append(int(np.argmin(np.abs(agent.vectors[:, 0] - a[0, 0]))))
    # 3 steps of the default, then vector 2, held 4 decisions before vector 1 may take over
    assert chosen == [0, 0, 0, 2, 2, 2, 2, 1, 1, 1, 1, 1]
    a, state = agent.predict(obs, state, episode_start=np.array([True]))
    assert np.allclose(a, agent.vectors[0])                   # a new episode warms up again


def test_context_files_are_checked(tmp_path: Path) -> None:
    agent = _agent(default="all", warmup_steps=2)
    p = agent.save(tmp_path / "ctx.json")
    again = load_agent(f"context:{p}")
    assert isinstance(again, ContextAgent) and again.warmup_steps == 2
    data = json.loads(p.read_text())
    for change, match in [({"layers": [{"weight": [[1.0]], "bias": [0.0]}]}, "layer 0"),
                          ({"default": "nope"}, "not one of the bank's labels"),
                          ({"warmup_steps": -1}, "warmup_steps"),
                          ({"vectors": [[2.0] * 15] * 3}, r"in \[-1, 1\]"),
                          ({"choice": "vote"}, "choice")]:
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps({**data, **change}))
        with pytest.raises(CheckpointError, match=match):
            load_agent(f"context:{bad}")
    # non-finite weights: JSON files cannot hold them (the reader refuses NaN), the constructor
    # checks them for agents built in code
    layers = [(np.array(layer["weight"]), np.array(layer["bias"])) for layer in data["layers"]]
    layers[0][0][0, 0] = np.nan
    with pytest.raises(CheckpointError, match="non-finite"):
        ContextAgent(data["vectors"], data["labels"], layers, NAMES)


def test_a_vector_switched_in_from_itself_scores_as_the_static_drive() -> None:
    from washout_gym.train.tuning.static import StaticScorer, SwitchInScorer

    cfg = EnvSpec("env/spms_static.yaml", {"max_episode_steps": 40}).build()
    names = ["steps-surge-s0", "pulses-roll-s0", "dryden-light-s0"]
    a = np.random.default_rng(2).uniform(-1, 1, (3, 15))
    static = StaticScorer(cfg, names)(a)
    for i in range(3):
        sw = SwitchInScorer(cfg, names[i:i + 1], a[i], [0.0, 1.5])(a[i:i + 1])
        for k in ("perceived_error_rms", "guard_activations", "stroke_violations"):
            assert sw[k][0] == pytest.approx(static[k][i], rel=1e-9, abs=1e-12), k
    other = SwitchInScorer(cfg, names[2:], np.zeros(15), [2.0])(a[2:])  # turbulence: a switch
    assert other["perceived_error_rms"][0] != pytest.approx(static["perceived_error_rms"][2])


def test_a_tiny_fit_runs_and_evaluates(tmp_path: Path) -> None:
    from washout_gym.train.evaluation.evaluation import evaluate
    from washout_gym.train.learning.context import ContextFitConfig, fit_context

    res = fit_context(ContextFitConfig(bank="pkg:washout/bank_channel_band.json", steps=20,
                                       hidden=(8,), warmup_s=1.0, max_scenarios=3),
                      tmp_path / "ctx.json", progress=False)
    assert np.isfinite(res.validation_headline) and res.path.is_file()
    agent = load_agent(f"context:{res.path}")
    assert isinstance(agent, ContextAgent) and agent.warmup_steps == 10
    out = evaluate(["reference", f"context:{res.path}"], scenarios=["steps-surge-s1"],
                   env_config=EnvSpec("env/spms.yaml", {"max_episode_steps": 30}),
                   plots=False, progress=False)
    rows = {r["agent"]: r for r in out.rows}
    assert set(rows) == {"reference", "context"}
    assert np.isfinite(rows["context"]["perceived_error_rms"])
