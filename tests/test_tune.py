"""Static tuning: a tiny CMA-ES run writes its outputs; malformed configs are clear errors."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from washout_gym.agents import StaticAgent
from washout_gym.envs.action import action_to_params
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.tuning.static import read_tune_config, run_tuning

ENV = {"config": "env/spms_static.yaml",
       "overrides": {"scenarios": {"names": ["steps-surge-s0"]}, "max_episode_steps": 20}}


def test_tiny_tuning_run(tmp_path: Path) -> None:
    cfg = read_tune_config({"env": ENV, "seed": 1, "budget": 7, "population": 3,
                            "output": str(tmp_path / "tuned")})
    res = run_tuning(cfg, progress=False)
    out = tmp_path / "tuned"
    for f in ("best.json", "history.csv", "convergence.png", "config.yaml"):
        assert (out / f).is_file(), f
    agent = StaticAgent.load(out / "best.json")
    assert agent.train_score == pytest.approx(res.best_score)
    assert res.best_score >= res.reference_score  # the reference (a = 0) is a candidate
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert int(rows[-1]["evaluations"]) >= 7
    # the resolved config reproduces the run
    again = read_tune_config(out / "config.yaml")
    assert again.budget == 7 and again.env.overrides == ENV["overrides"]


def test_tune_config_errors(tmp_path: Path) -> None:
    base = {"env": ENV, "budget": 4, "output": str(tmp_path)}
    with pytest.raises(ConfigError, match="unknown key"):
        read_tune_config({**base, "popsize": 4})
    with pytest.raises(ConfigError, match="held-out"):
        read_tune_config({**base, "env": {"config": "env/spms_static.yaml",
                                          "overrides": {"scenarios": {"split": "heldout"}}}})
    with pytest.raises(ConfigError, match="held-out"):
        read_tune_config({**base, "env": {"config": "env/spms_static.yaml", "overrides": {
            "scenarios": {"names": ["multisine-lateral-s0"]}}}})
    with pytest.raises(ConfigError, match="static env"):
        read_tune_config({**base, "env": {"config": "env/spms.yaml"}})
    with pytest.raises(ConfigError, match="budget"):
        read_tune_config({**base, "budget": "many"})


def test_washout_yaml_is_the_tuned_vector(tmp_path: Path) -> None:
    """washout.yaml makes the tuned vector the env's reference: a = 0 then gives the tuned
    parameters (residual learning around the tuned set)."""
    import numpy as np

    from washout_gym.envs.config.env import load_env_config
    from washout_gym.train.commands.cli import main

    cfg = read_tune_config({"env": ENV, "budget": 3, "population": 2,
                            "output": str(tmp_path / "t")})
    run_tuning(cfg, progress=False)
    (tmp_path / "t" / "washout.yaml").unlink()
    assert main(["tune", "--export-washout", str(tmp_path / "t" / "best.json")]) == 0
    agent = StaticAgent.load(tmp_path / "t" / "best.json")
    env = cfg.env.build()
    tuned = action_to_params(env, agent.action[None])[0]
    res = load_env_config("env/spms.yaml", reference=str(tmp_path / "t" / "washout.yaml"))
    assert np.allclose(action_to_params(res, np.zeros((1, len(res.action))))[0], tuned)


def test_headline_objective(tmp_path: Path) -> None:
    env = {"config": "env/spms_static.yaml",
           "overrides": {"scenarios": {"names": ["steps-surge-s0", "sines-roll-s0"]},
                         "max_episode_steps": 30}}
    cfg = read_tune_config({"env": env, "objective": "headline", "budget": 9,
                            "population": 4, "output": str(tmp_path / "h")})
    res = run_tuning(cfg, progress=False)
    agent = StaticAgent.load(tmp_path / "h" / "best.json")
    assert agent.extra["objective"] == "headline"
    # score = minus the macro mean log-ratio: 0 for the reference, never worse than it
    assert res.reference_score == 0.0 and res.best_score >= 0.0


def test_bank_per_family_from_training_only(tmp_path: Path) -> None:
    import json

    names = ["steps-surge-s0", "steps-roll-s0", "sines-roll-s0"]
    env = {"config": "env/spms_static.yaml",
           "overrides": {"scenarios": {"names": names}, "max_episode_steps": 30}}
    cfg = read_tune_config({"env": env, "bank": "family", "objective": "headline",
                            "budget": 5, "population": 4, "output": str(tmp_path / "b")})
    res = run_tuning(cfg, progress=False)
    bank = json.loads(res.agent_path.read_text())
    assert res.agent_path.name == "bank.json" and bank["kind"] == "bank"
    assert bank["context"] == "family"
    vec = {v["label"]: v for v in bank["vectors"]}
    assert set(vec) == {"steps", "sines", "all"}
    assert vec["steps"]["scenarios"] == ["steps-surge-s0", "steps-roll-s0"]
    assert vec["all"]["scenarios"] == names               # the fallback: every scenario
    assert len(vec["sines"]["action"]) == len(bank["action_names"])
    assert vec["sines"]["train_score"] >= vec["sines"]["reference_score"] == 0.0
    # the sines vector is scored on the sines family's validation scenarios, never held out
    val = vec["sines"]["validation"]
    assert val["scenarios"] and all("-s3" in n for n in val["scenarios"])
    # switched in: the contexts' vectors are scored after 1 s of the 'all' vector
    sw = read_tune_config({**cfg.to_dict(), "switch_in_s": [1.0],
                           "output": str(tmp_path / "sw")})
    bank2 = json.loads(run_tuning(sw, progress=False).agent_path.read_text())
    assert bank2["tuner"]["switch_in_s"] == [1.0]
    assert {v["label"] for v in bank2["vectors"]} == {"steps", "sines", "all"}
    with pytest.raises(ConfigError, match="switch_in_s"):
        read_tune_config({**cfg.to_dict(), "switch_in_s": "3"})
    with pytest.raises(ConfigError, match="held-out"):
        read_tune_config({**cfg.to_dict(), "env": {
            "config": "env/spms_static.yaml",
            "overrides": {"scenarios": {"names": ["omct-roll-k+0"]}}}})


def test_channel_band_contexts() -> None:
    from washout_gym.envs.config.env import load_env_config
    from washout_gym.train.tuning.static import contexts_of

    cfg = load_env_config("env/spms_static.yaml")
    names = ["steps-roll-s0", "sines_high-surge-s0", "sines_low-heave-s0", "sines-yaw-s0"]
    assert contexts_of(cfg, names, "channel-band") == ["p:low", "fx:high", "fz:low", "r:mid"]


def test_length_buckets_cover_every_index() -> None:
    import numpy as np

    from washout_gym.train.tuning.static import length_buckets

    lengths = np.array([100, 6000, 100, 2000, 6000, 100])
    b = length_buckets(lengths, fixed=1.0)
    assert sorted(int(i) for g in b for i in g) == list(range(6))
    assert len(b) == 3  # cheap to split at 1 member of fixed cost
    assert len(length_buckets(lengths, fixed=1e6)) == 1  # never worth it


# ---------------------------------------------------------------------------------------------
# The output folder: an earlier tuning is replaced only with --overwrite, another command's
# output never (train/common/output_folder.py)
# ---------------------------------------------------------------------------------------------

def _tiny_config(tmp_path: Path, **more: object) -> Path:
    import yaml

    path = tmp_path / "tune.yaml"
    path.write_text(yaml.safe_dump({"env": ENV, "budget": 4, "population": 3,
                                    "output": str(tmp_path / "unused"), **more}))
    return path


def _contents(folder: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in folder.iterdir() if f.is_file()
            and f.name != ".lock"}


def _training_run(folder: Path) -> dict[str, bytes]:
    """A folder as `washout-gym train` leaves it (its files by name; contents immaterial)."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text("# resolved training config (from ppo.yaml); "
                                        "reproduce with: washout-gym train --config <this "
                                        "file>\nalgo: ppo\n")
    for name in ("best.zip", "last.zip", "env.json", "state.json"):
        (folder / name).write_bytes(b"the run's " + name.encode())
    return _contents(folder)


def test_tune_into_an_earlier_tuning_needs_overwrite(tmp_path: Path, capsys) -> None:
    # before: a second `tune --output DIR` silently replaced the first one's best.json
    from washout_gym.train.commands.cli import main

    conf, out = _tiny_config(tmp_path), tmp_path / "t"
    assert main(["tune", "--config", str(conf), "--output", str(out), "--no-progress"]) == 0
    before = _contents(out)
    capsys.readouterr()
    assert main(["tune", "--config", str(conf), "--output", str(out), "--seed", "5",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "already holds a static tuning (best.json" in err and "--overwrite" in err
    assert _contents(out) == before
    assert main(["tune", "--config", str(conf), "--output", str(out), "--seed", "5",
                 "--overwrite", "--no-progress"]) == 0
    assert StaticAgent.load(out / "best.json").extra["tuner"]["seed"] == 5
    # a bank replacing the single vector leaves no stale best.json / washout.yaml beside it
    assert main(["tune", "--config", str(conf), "--output", str(out), "--bank", "family",
                 "--overwrite", "--no-progress"]) == 0
    assert (out / "bank.json").is_file()
    assert not (out / "best.json").exists() and not (out / "washout.yaml").exists()


def test_tune_never_writes_into_a_training_run(tmp_path: Path, capsys) -> None:
    # before: `tune --output RUN` replaced the training run's config.yaml with the tuner's
    from washout_gym.train.commands.cli import main

    conf, run = _tiny_config(tmp_path), tmp_path / "run"
    before = _training_run(run)
    for extra in ([], ["--overwrite"]):
        assert main(["tune", "--config", str(conf), "--output", str(run), "--no-progress",
                     *extra]) == 2
        err = capsys.readouterr().err
        assert "holds a training run" in err and "washout-gym train" in err
        assert _contents(run) == before
    # nor over a config.yaml of the user's own (one no washout-gym command wrote)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "config.yaml").write_text("# my notes\nbudget: 4\n")
    assert main(["tune", "--config", str(conf), "--output", str(mine), "--overwrite",
                 "--no-progress"]) == 2
    assert "config.yaml not written by washout-gym" in capsys.readouterr().err
    assert (mine / "config.yaml").read_text() == "# my notes\nbudget: 4\n"
    assert sorted(f.name for f in mine.iterdir() if f.name != ".lock") == ["config.yaml"]


def test_a_failed_tune_leaves_the_earlier_config(tmp_path: Path, capsys) -> None:
    # before: config.yaml was written before the env was built, so a config that failed
    # (here an unknown scenario) replaced the earlier tuning's config.yaml beside its best.json
    from washout_gym.train.commands.cli import main

    out = tmp_path / "t"
    assert main(["tune", "--config", str(_tiny_config(tmp_path)), "--output", str(out),
                 "--no-progress"]) == 0
    before = _contents(out)
    bad = _tiny_config(tmp_path, env={**ENV, "overrides": {
        **ENV["overrides"], "scenarios": {"names": ["no-such-scenario"]}}})
    capsys.readouterr()
    assert main(["tune", "--config", str(bad), "--output", str(out), "--overwrite",
                 "--no-progress"]) == 2
    assert "unknown scenario 'no-such-scenario'" in capsys.readouterr().err
    assert _contents(out) == before


def test_a_front_into_an_earlier_front_needs_overwrite(tmp_path: Path, capsys) -> None:
    from washout_gym.train.commands.cli import main

    conf = _tiny_config(tmp_path, objective="headline")
    out = tmp_path / "t"
    args = ["tune", "--config", str(conf), "--output", str(out), "--front", "2",
            "--front-budget", "3", "--no-progress"]
    assert main(args) == 0
    before = _contents(out / "front")
    best = StaticAgent.load(out / "best.json")
    # the front on an existing tuning (--start) adds front/ beside it: refused when there is one
    assert main([*args, "--start", str(out / "best.json")]) == 2
    assert "already holds a static Pareto front (front.json" in capsys.readouterr().err
    assert _contents(out / "front") == before
    assert main([*args, "--start", str(out / "best.json"), "--overwrite"]) == 0
    assert StaticAgent.load(out / "best.json").action.tolist() == best.action.tolist()


def test_a_return_tuning_whose_reference_scores_0_prints_no_nan(tmp_path: Path,
                                                                 capsys) -> None:
    # before: "training score (mean episode return): 0 (reference drive 0, +nan %)"
    import json

    from washout_gym.train.commands.cli import main

    zero = {k: 0.0 for k in ("perceived_error", "envelope_hit", "guard_activation",
                             "stroke_violation", "action_change")}
    env = {**ENV, "overrides": {**ENV["overrides"], "reward": zero}}  # every return is 0
    conf = _tiny_config(tmp_path, env=env, objective="return")
    out = tmp_path / "t"
    assert main(["tune", "--config", str(conf), "--output", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "reference drive 0, +0 absolute; % n/a: the reference scores 0)" in printed
    assert "nan" not in printed.lower()

    def refuse(constant: str) -> float:
        raise AssertionError(f"{constant} written in best.json")

    best = json.loads((out / "best.json").read_text(), parse_constant=refuse)
    assert best["train_score"] == 0 and best["reference_score"] == 0
    from washout_gym.train.commands.tune import return_change

    assert return_change(-1.5, -2.0) == "+25.0 %"
    assert return_change(3.0, 0.0) == "+3 absolute; % n/a: the reference scores 0"


def test_tune_records_its_config_as_the_user_named_it(tmp_path: Path, capsys,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    # before: config.yaml's header and washout.yaml's note held the config's absolute path,
    # "# resolved tune config (from <the absolute path of work/tune.yaml>)", however named
    from washout_gym.train.commands.cli import main

    work, elsewhere = tmp_path / "work", tmp_path / "elsewhere"
    work.mkdir()
    elsewhere.mkdir()
    mine, theirs = _tiny_config(work), _tiny_config(elsewhere)
    monkeypatch.chdir(work)
    cases = [("tune.yaml", "tune.yaml"),                    # under the working directory
             (str(mine), "tune.yaml"),                      # there, typed absolute
             ("../elsewhere/tune.yaml", "../elsewhere/tune.yaml"),  # outside: as typed
             (str(theirs), str(theirs))]                    # outside, typed absolute
    for i, (given, recorded) in enumerate(cases):
        out = f"out{i}"
        assert main(["tune", "--config", given, "--output", out, "--no-progress"]) == 0
        config = (work / out / "config.yaml").read_text()
        washout = (work / out / "washout.yaml").read_text()
        assert config.splitlines()[0] == f"# resolved tune config (from {recorded})"
        assert washout.startswith(f"# CMA-ES static tuning ({recorded}), training score ")
        if recorded != str(theirs):
            assert str(tmp_path) not in config and str(tmp_path) not in washout
    capsys.readouterr()
