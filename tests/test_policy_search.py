"""Closed-loop policy search (train/tuning/policy_search.py, agents/policy.py): the env centred on
the tuned vector, the zero policy is the tuned vector, the file round-trips and evaluates,
held-out scenarios are never flown, bad configs are clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from washout_gym.agents import load_agent
from washout_gym.agents.policy import PolicyAgent, feature_index, linear_actions
from washout_gym.agents.static import StaticAgent
from washout_gym.envs.action import action_to_params
from washout_gym.envs.config.env import load_env_config
from washout_gym.envs.util.errors import CheckpointError, ConfigError
from washout_gym.train.common.headline import macro_log_ratio
from washout_gym.train.tuning.policy_search import (
    PopulationScorer,
    read_policy_config,
    run_policy_search,
)
from washout_gym.train.tuning.static import StaticScorer

ROOT = Path(__file__).resolve().parents[1]
TUNED = ROOT / "docs" / "results" / "agents" / "tuned.json"
TRAIN = ["steps-surge-s0", "sines-roll-s0"]
VAL = ["sines-surge-s3", "sines-roll-s3"]


def _config(tmp_path: Path, **more: object) -> dict:
    cfg: dict = {"env": {"config": "pkg:env/spms_tuned.yaml",
                         "overrides": {"decision_interval": 0.1, "max_episode_steps": 20,
                                       "scenarios": {"names": TRAIN}}},
                 "search": {"generations": 2, "population": 3, "seed": 1},
                 "validation": {"scenarios": VAL}, "output": str(tmp_path / "policy")}
    cfg.update(more)
    return cfg


def test_env_centred_on_the_tuned_vector() -> None:
    cfg = load_env_config("pkg:env/spms_tuned.yaml")
    tuned = StaticAgent.load(TUNED)
    params = action_to_params(cfg, np.zeros((1, len(cfg.action))))[0]
    plain = load_env_config("pkg:env/spms_static.yaml")
    want = action_to_params(plain, tuned.action[None])[0]
    np.testing.assert_allclose(params, want, rtol=1e-12)
    # no tuned value sits at a bound of the centred map (span), unlike the fixed ranges
    for p in cfg.action:
        assert p.low < p.reference < p.high or p.low == 0.0, p
    assert cfg.reward.shadow is None                   # the shadow drive is the reference
    with pytest.raises(ConfigError, match="either span or low/high"):
        load_env_config("pkg:env/spms_tuned.yaml",
                        action={"gain_x": {"span": 0.5, "low": 0.1}})
    with pytest.raises(ConfigError, match="span"):
        load_env_config("pkg:env/spms_tuned.yaml",
                        action={"omega_x": {"span": 0.5, "log": True}})


def test_json_reference_must_be_a_static_agent(tmp_path: Path) -> None:
    bad = tmp_path / "bank.json"
    bad.write_text(json.dumps({"kind": "bank", "vectors": []}))
    with pytest.raises(ConfigError, match="static agent file"):
        load_env_config("pkg:env/spms.yaml", reference=str(bad))


def test_zero_policy_reproduces_the_tuned_vector(tmp_path: Path) -> None:
    """The zero policy's training headline is the tuned vector's in the static tuner's
    scorer (same scenarios and window), to 1e-9."""
    cfg = read_policy_config(_config(tmp_path))
    env = cfg.env.build()
    idx = feature_index(env, cfg.features)
    f, a = idx.size, env.action_size
    zero = PopulationScorer(env, TRAIN, 2, idx, np.zeros(f), np.ones(f))(
        np.zeros((2, a, f)), np.zeros((2, a)))
    ref = PopulationScorer(cfg.env.build(reference=cfg.headline_reference), TRAIN, 1, idx,
                           np.zeros(f), np.ones(f))(np.zeros((1, a, f)), np.zeros((1, a)))
    static = load_env_config("pkg:env/spms_static.yaml", max_episode_steps=20,
                             scenarios={"names": TRAIN})
    tuned = StaticAgent.load(TUNED)
    st = StaticScorer(static, TRAIN + TRAIN)(np.stack([tuned.action] * 2 +
                                                      [np.zeros_like(tuned.action)] * 2))
    np.testing.assert_allclose(zero["perceived_error_rms"][0], st["perceived_error_rms"][:2],
                               rtol=1e-9)
    np.testing.assert_allclose(zero["perceived_error_rms"][1], zero["perceived_error_rms"][0],
                               rtol=1e-12)
    np.testing.assert_allclose(ref["perceived_error_rms"][0], st["perceived_error_rms"][2:],
                               rtol=1e-9)
    for k in ("envelope_hits", "guard_activations", "steps"):
        np.testing.assert_array_equal(zero[k][0], st[k][:2])
    fam = ["steps", "sines"]
    h = macro_log_ratio(zero["perceived_error_rms"][:1], ref["perceived_error_rms"][0], fam)
    hs = macro_log_ratio(st["perceived_error_rms"][None, :2], st["perceived_error_rms"][2:],
                         fam)
    assert h[0] == pytest.approx(hs[0], rel=1e-9, abs=1e-12)


def test_batched_policies_act_per_member() -> None:
    rng = np.random.default_rng(0)
    w, b, z = rng.normal(size=(3, 4, 5)), rng.normal(size=(3, 4)), rng.normal(size=(3, 2, 5))
    a = linear_actions(w, b, z)
    for k in range(3):
        for s in range(2):
            np.testing.assert_allclose(a[k, s], np.clip(w[k] @ z[k, s] + b[k], -1, 1),
                                       rtol=1e-12)


def test_tiny_search_round_trip_and_splits(tmp_path: Path) -> None:
    cfg = read_policy_config(_config(tmp_path))
    res = run_policy_search(cfg, progress=False)
    # only the named training and validation scenarios were flown: nothing held out
    assert res.flown == set(TRAIN) | set(VAL)
    assert res.validation["objective"] <= res.base_validation["objective"] + 1e-12
    out = tmp_path / "policy"
    for f in ("policy.json", "checkpoint.json", "history.csv", "config.yaml"):
        assert (out / f).is_file(), f
    data = json.loads((out / "policy.json").read_text())
    assert data["kind"] == "policy" and data["search"]["validation_scenarios"] == VAL
    agent = load_agent(f"policy:{out / 'policy.json'}")
    assert isinstance(agent, PolicyAgent)
    again = PolicyAgent.load(out / "policy.json")
    np.testing.assert_array_equal(again.weight, agent.weight)
    # it acts in its own env as the search flew it: one decision, batched == one by one
    env = cfg.env.build()
    agent.bind(env)
    obs = np.random.default_rng(1).normal(size=(4, agent._index.max() + 1)).astype(np.float32)
    batch, _ = agent.predict(obs)
    one, _ = agent.predict(obs[2])
    np.testing.assert_allclose(batch[2], one, rtol=1e-6)
    # resume continues from the checkpoint
    res2 = run_policy_search(read_policy_config(_config(tmp_path, search={
        "generations": 1, "population": 3, "seed": 1})), progress=False, resume=True)
    assert res2.history[0]["generation"] == 3
    assert res2.validation["objective"] <= res.validation["objective"] + 1e-12


def test_zero_policy_file_evaluates_as_tuned(tmp_path: Path) -> None:
    """A zero policy evaluated by the evaluation's env rules flies the tuned vector."""
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation.evaluation import agent_env_config, run_episodes

    cfg = read_policy_config(_config(tmp_path))
    env = cfg.env.build()
    idx = feature_index(env, cfg.features)
    zero = PolicyAgent(np.zeros((env.action_size, idx.size)), np.zeros(env.action_size),
                       np.zeros(idx.size), np.ones(idx.size), cfg.features,
                       [p.name for p in env.action], tuple(p.name for p in env.action),
                       env_spec=cfg.env.to_dict())
    zero.save(tmp_path / "zero.json")
    agent = load_agent(f"policy:{tmp_path / 'zero.json'}")
    base = EnvSpec("pkg:env/spms.yaml")
    names = ["steps-surge-s0"]
    rows = run_episodes(agent, agent_env_config(agent, base, names), names)
    tuned = load_agent(f"tuned:{TUNED}")
    want = run_episodes(tuned, agent_env_config(tuned, base, names), names)
    assert rows[0]["perceived_error_rms"] == pytest.approx(want[0]["perceived_error_rms"],
                                                           rel=1e-9)


def test_policy_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown key"):
        read_policy_config(_config(tmp_path, popsize=3))
    with pytest.raises(ConfigError, match="static env variant"):
        read_policy_config(_config(tmp_path, env={"config": "pkg:env/spms_static.yaml"}))
    with pytest.raises(ConfigError, match="policy.outputs"):
        read_policy_config(_config(tmp_path, policy={"outputs": ["gain_q"]}))
    with pytest.raises(ConfigError, match="policy.features"):
        read_policy_config(_config(tmp_path, policy={"features": ["action_bank"]}))
    with pytest.raises(ConfigError, match="generations"):
        read_policy_config(_config(tmp_path, search={"generations": 0}))
    with pytest.raises(ConfigError, match="budget"):
        read_policy_config(_config(tmp_path, objective={"budget": {"tolerance": -1}}))
    with pytest.raises(ConfigError, match="held-out"):
        read_policy_config(_config(tmp_path, env={
            "config": "pkg:env/spms_tuned.yaml",
            "overrides": {"scenarios": {"names": ["dryden-light-s3"]}}}))
    cfg = read_policy_config(_config(tmp_path, validation={"scenarios": ["dryden-light-s3"]}))
    with pytest.raises(ConfigError, match="validation"):
        run_policy_search(cfg, progress=False)
    with pytest.raises(CheckpointError, match="kind"):
        PolicyAgent.load(TUNED)


def test_interrupt_leaves_a_usable_policy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                          ) -> None:
    import cma

    calls = {"n": 0}
    tell = cma.CMAEvolutionStrategy.tell

    def stop_after_one(self: cma.CMAEvolutionStrategy, *a: object, **k: object) -> None:
        calls["n"] += 1
        if calls["n"] > 1:
            raise KeyboardInterrupt
        tell(self, *a, **k)

    monkeypatch.setattr(cma.CMAEvolutionStrategy, "tell", stop_after_one)
    cfg = read_policy_config(_config(tmp_path, search={"generations": 5, "population": 3}))
    res = run_policy_search(cfg, progress=False)
    assert res.interrupted and len(res.history) == 1
    agent = PolicyAgent.load(tmp_path / "policy" / "policy.json")
    assert agent.search["interrupted"] is True


def test_headroom_known_answer(tmp_path: Path) -> None:
    import math

    from washout_gym.train.evaluation.headroom import ALL, headroom_rows, write_headroom

    fam = "agent,family,headline\n"
    for agent, a, b in (("tuned", -0.2, -0.1), ("oracle", -0.4, -0.1), ("policy", -0.3, 0.0),
                        ("reference", 0.0, 0.0)):
        fam += f"{agent},f1,{math.expm1(a)}\n{agent},f2,{math.expm1(b)}\n"
    (tmp_path / "families.csv").write_text(fam)
    (tmp_path / "summary.csv").write_text("agent,headline_log\ntuned,-0.15\noracle,-0.25\n"
                                          "policy,-0.15\nreference,0\n")
    compared, rows = headroom_rows(tmp_path)
    assert compared == ["policy"]
    by = {r["family"]: r for r in rows}
    assert by["f1"]["policy_captured"] == pytest.approx(0.5)
    assert math.isnan(by["f2"]["policy_captured"])       # no headroom: oracle == tuned
    assert by[ALL]["policy_captured"] == pytest.approx(0.0)
    assert "(50 %)" in write_headroom(tmp_path).read_text()
    (tmp_path / "families.csv").write_text("agent,family,headline\npolicy,f1,0.1\n")
    with pytest.raises(ConfigError, match="no agent 'tuned'"):
        headroom_rows(tmp_path)


def test_tune_policy_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    from washout_gym.train.commands.cli import main

    cfg = _config(tmp_path, search={"generations": 1, "population": 2})
    path = tmp_path / "policy.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["tune", "--policy", str(path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "policy (closed-loop search" in out and "member-sim-steps/s" in out
    assert (tmp_path / "policy" / "policy.json").is_file()
    assert main(["tune", "--policy", str(path), "--generations", "0"]) == 2


def test_tune_policy_records_its_config_as_the_user_named_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    # before: "# resolved policy-search config (from <the absolute path of policy.yaml>)"
    import yaml

    from washout_gym.train.commands.cli import main

    cfg = _config(tmp_path, search={"generations": 1, "population": 2}, output="policy")
    (tmp_path / "policy.yaml").write_text(yaml.safe_dump(cfg))
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--policy", "policy.yaml", "--no-progress"]) == 0
    text = (tmp_path / "policy" / "config.yaml").read_text()
    assert text.splitlines()[0] == "# resolved policy-search config (from policy.yaml)"
    assert str(tmp_path) not in text
    capsys.readouterr()


def test_tune_policy_into_an_earlier_search_or_a_training_run(tmp_path: Path, capsys) -> None:
    # before: a new search into a folder holding one silently replaced its policy.json and
    # checkpoint.json, and one into a training run's folder replaced its config.yaml
    import yaml

    from washout_gym.train.commands.cli import main

    path = tmp_path / "policy.yaml"
    path.write_text(yaml.safe_dump(_config(tmp_path, search={"generations": 1,
                                                             "population": 2})))
    out = tmp_path / "policy"

    def contents(folder: Path) -> dict[str, bytes]:
        return {f.name: f.read_bytes() for f in folder.iterdir()
                if f.is_file() and f.name != ".lock"}

    assert main(["tune", "--policy", str(path), "--no-progress"]) == 0
    before = contents(out)
    capsys.readouterr()
    assert main(["tune", "--policy", str(path), "--seed", "4", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "already holds a policy search (policy.json, checkpoint.json" in err
    assert "--overwrite" in err
    assert contents(out) == before
    assert main(["tune", "--policy", str(path), "--seed", "4", "--overwrite",
                 "--no-progress"]) == 0
    assert contents(out)["policy.json"] != before["policy.json"]
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text("# resolved training config (from x.yaml)\nalgo: ppo\n")
    (run / "last.zip").write_bytes(b"a checkpoint")
    run_before = contents(run)
    assert main(["tune", "--policy", str(path), "--output", str(run), "--overwrite",
                 "--no-progress"]) == 2
    assert "holds a training run (last.zip" in capsys.readouterr().err
    assert contents(run) == run_before
