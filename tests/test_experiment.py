"""``washout-gym experiment`` (anchors only, tiny budgets): one command writes the report and
the agents it evaluated, and agents.txt re-evaluates them."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml

from washout_gym.train.commands.cli import main

SCEN = ["steps-pitch-s1", "omct-sway-k+1"]


def _tiny_tune(folder: Path) -> None:
    """A tune config of 3 evaluations on one short scenario, as ``folder/tune.yaml``."""
    (folder / "tune.yaml").write_text(yaml.safe_dump({
        "env": {"config": "env/spms_static.yaml",
                "overrides": {"scenarios": {"names": ["steps-pitch-s0"]},
                              "max_episode_steps": 20}},
        "budget": 3, "population": 2, "output": "unused"}))


def _no_tuning(*args, **kwargs):
    """Stands in for the tuning step (``pipeline._tune``) in the tests of the early checks."""
    raise AssertionError("the tuning ran before the inputs were checked")


def _refused_before_tuning(folder: Path, capsys, base: list[str],
                           cases: tuple[tuple[list[str], str], ...]) -> None:
    """Each ``(extra arguments, needle)`` of ``cases`` after ``base``: exit 2, ``needle`` in
    the error, no tuning, no runs or results folder in ``folder``."""
    for extra, needle in cases:
        capsys.readouterr()
        assert main([*base, *extra]) == 2, extra
        out, err = capsys.readouterr()
        assert needle in err and "static tuning" not in out, (extra, err)
        assert not (folder / "runs").exists() and not (folder / "res").exists()


def test_experiment_anchors_and_agents_txt(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _tiny_tune(tmp_path)
    args = ["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output", "res",
            "--scenarios", *SCEN, "--oracle-budget", "5", "--no-progress", "--no-plots"]
    assert main(args) == 0
    specs = (tmp_path / "res" / "agents.txt").read_text().split()
    assert specs == ["still", "reference", "tuned=tuned:res/agents/tuned.json",
                     "oracle=oracle:res/agents/oracle.json"]
    rows = list(csv.DictReader((tmp_path / "res" / "results.csv").open()))
    assert {r["agent"] for r in rows} == {"still", "reference", "tuned", "oracle"}
    assert len(rows) == 4 * len(SCEN)
    assert (tmp_path / "res" / "report.md").is_file()
    # the committed list re-evaluates the same agents
    assert main(["evaluate", "--agents", *specs, "--scenarios", *SCEN, "--output", "again",
                 "--no-progress", "--no-plots"]) == 0
    again = {(r["agent"], r["scenario"]): r["perceived_error_rms"]
             for r in csv.DictReader((tmp_path / "again" / "results.csv").open())}
    assert again == {(r["agent"], r["scenario"]): r["perceived_error_rms"] for r in rows}


def test_experiment_runs_the_policy_search_and_centres_learners_on_its_tuned_vector(
        tmp_path: Path, monkeypatch, capsys) -> None:
    import json

    from washout_gym.agents import load_agent
    from washout_gym.envs.config.paths import resolve_path

    monkeypatch.chdir(tmp_path)
    _tiny_tune(tmp_path)
    centred = {"config": "pkg:env/spms_tuned.yaml",
               "overrides": {"decision_interval": 0.5, "max_episode_steps": 4,
                             "scenarios": {"names": ["steps-pitch-s0"]}}}
    (tmp_path / "search.yaml").write_text(yaml.safe_dump({
        "env": centred, "search": {"generations": 1, "population": 2},
        "validation": {"scenarios": ["sines-roll-s3"]}, "output": "unused"}))
    (tmp_path / "learner.yaml").write_text(yaml.safe_dump({
        "algo": "ppo", "total_timesteps": 16, "n_envs": 2,
        "env": {**centred, "overrides": {**centred["overrides"],
                                         "motion_command": {"mode": "residual"}}},
        "policy": {"net_arch": [8]}, "hyperparameters": {"n_steps": 8, "batch_size": 16,
                                                         "n_epochs": 1},
        "evaluation": {"split": "validation", "every_steps": 16, "max_scenarios": 1},
        "output": "unused"}))
    args = ["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output", "res",
            "--scenarios", *SCEN, "--no-oracle", "--no-progress", "--no-plots",
            "--train-config", "learner.yaml", "--policy-config", "search.yaml",
            "--config-seeds", "search=0,3", "--centre-on-tuned", "learner", "search"]
    (tmp_path / "forecast.yaml").write_text(yaml.safe_dump({
        "lags": [2], "lag_steps": [10], "knots": 3, "knot_steps": 10, "ridge": [0.01],
        "stride_steps": 100, "mpc": {"horizon_s": 0.5, "fine_s": 0.3}}))
    assert main([*args, "--forecast", "forecast.yaml"]) == 0
    specs = (tmp_path / "res" / "agents.txt").read_text().split()
    assert specs == ["still", "reference", "tuned=tuned:res/agents/tuned.json",
                     "learner_s0=ppo:res/agents/learner_s0",
                     "search_s0=policy:res/agents/search_s0.json",
                     "search_s3=policy:res/agents/search_s3.json",
                     "mpc_adaptive=mpc:res/agents/forecast/adaptive.yaml"]
    rows = list(csv.DictReader((tmp_path / "res" / "results.csv").open()))
    assert {r["agent"] for r in rows} == {"still", "reference", "tuned", "learner_s0",
                                          "search_s0", "search_s3", "mpc_adaptive"}
    # both act around this run's tuned vector (a copy of it travels with each), not the
    # committed one env/spms_tuned.yaml names
    tuned = json.loads((tmp_path / "res" / "agents" / "tuned.json").read_text())
    for spec in specs[3:-1]:
        agent = load_agent(spec)
        ref = agent.env_spec["overrides"]["reference"]
        assert json.loads(resolve_path(ref).read_text())["action"] == tuned["action"], spec
    # a --config-seeds entry that names no config, or no seeds, is refused before tuning
    for bad, needle in (("other=1", "no train or policy config has that stem"),
                        ("search=", "expected STEM=S,S,..."),
                        ("search=1,1", "expected distinct non-negative integers"),
                        ("search=1 --centre-on-tuned other", "no train or policy config")):
        capsys.readouterr()
        assert main([*args, "--config-seeds", *bad.split()]) != 0
        out, err = capsys.readouterr()
        assert needle in err and "static tuning" not in out


def test_experiment_checks_train_configs_and_scenarios_before_tuning(
        tmp_path: Path, monkeypatch, capsys) -> None:
    """A --total-timesteps below one PPO rollout (the override applied to every train config,
    one acting around the tuned vector included) and an unknown --scenarios name are refused,
    exit 2, before the tuning runs, with the errors the training / evaluation would give."""
    from washout_gym.train.experiment import pipeline

    monkeypatch.setattr(pipeline, "_tune", _no_tuning)
    monkeypatch.chdir(tmp_path)
    _tiny_tune(tmp_path)
    (tmp_path / "learner.yaml").write_text(yaml.safe_dump({
        "algo": "ppo", "total_timesteps": 16, "n_envs": 2,
        "env": {"config": "pkg:env/spms.yaml", "reference_from_tuning": True},
        "hyperparameters": {"n_steps": 8, "batch_size": 16, "n_epochs": 1},
        "output": "unused"}))
    base = ["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output", "res",
            "--no-oracle", "--no-progress", "--no-plots"]
    cases = (
        (["--train-config", "learner.yaml", "--total-timesteps", "8"],
         "learner.yaml: key 'total_timesteps' (--total-timesteps): value 8 is not allowed; "
         "expected at least 16, one PPO rollout"),
        (["--train-config", "learner.yaml", "--total-timesteps", "8", "--centre-on-tuned",
          "learner"], "value 8 is not allowed; expected at least 16"),
        (["--scenarios", "steps-pitch-s1", "no-such-scenario"],
         "unknown scenario(s) ['no-such-scenario']"),
    )
    _refused_before_tuning(tmp_path, capsys, base, cases)


def test_experiment_checks_later_steps_inputs_before_tuning(
        tmp_path: Path, monkeypatch, capsys) -> None:
    """A bad input of a step after the tuning (a policy-search config, the context bank and
    its env, the forecast config, an oracle start or cache file) and a bad tune config with no
    train config are refused, exit 2, before the tuning runs, with the errors those steps
    give."""
    import json

    from washout_gym.train.experiment import pipeline

    monkeypatch.setattr(pipeline, "_tune", _no_tuning)
    monkeypatch.chdir(tmp_path)
    _tiny_tune(tmp_path)
    tune = yaml.safe_load((tmp_path / "tune.yaml").read_text())
    (tmp_path / "tune_unknown.yaml").write_text(yaml.safe_dump({**tune, "no_such_key": 1}))
    (tmp_path / "search.yaml").write_text(yaml.safe_dump({
        "env": {"config": "pkg:env/spms_tuned.yaml"}, "no_such_key": 1, "output": "unused"}))
    (tmp_path / "forecast.yaml").write_text(yaml.safe_dump({"knots": 3, "no_such_key": 1}))
    (tmp_path / "bad.json").write_text('{"kind": "oracle", ')
    (tmp_path / "static.json").write_text(json.dumps({"kind": "static"}))
    base = ["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output", "res",
            "--scenarios", *SCEN, "--no-progress", "--no-plots"]
    unknown = "unknown key(s) ['no_such_key']"
    cases = (
        (["--no-oracle", "--policy-config", "missing.yaml"],
         "config file 'missing.yaml' not found"),
        (["--no-oracle", "--policy-config", "search.yaml"], f"search.yaml: {unknown}"),
        (["--no-oracle", "--context", "bad.json"], "bad.json: not valid JSON"),
        (["--no-oracle", "--context", "--env-config", "pkg:env/spms_static.yaml"],
         "a context agent acts in a dynamic env"),
        (["--no-oracle", "--forecast", "forecast.yaml"], f"forecast.yaml: {unknown}"),
        (["--oracle-start", "missing.json"], "static agent file 'missing.json' does not exist"),
        (["--oracle-start", "static.json"], "static agent file 'static.json' lacks a field"),
        (["--oracle-cache", "bad.json"], "oracle file 'bad.json' is unreadable"),
        (["--oracle-cache", "static.json"], "'static.json' is not an oracle file"),
        (["--no-oracle", "--tune-config", "tune_unknown.yaml"], f"tune_unknown.yaml: {unknown}"),
    )
    _refused_before_tuning(tmp_path, capsys, base, cases)
    # a good policy config acting around the tuned vector passes the checks (read around the
    # tune env's reference until the tuning has written the tuned set): the tuning is reached
    with pytest.raises(AssertionError, match="the tuning ran"):
        main([*base, "--no-oracle", "--policy-config", "pkg:tune/policy_demo.yaml",
              "--centre-on-tuned", "policy_demo"])
