"""One path rule (envs/config/paths.py): a relative path written in a file is relative to that
file, a shipped config is ``pkg:NAME`` or a name found nowhere else, the working directory never
shadows a shipped config, run metadata stores relative paths with content hashes (a moved or
substituted file is an error), and committed files carry no machine paths."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from washout_gym.agents import load_agent
from washout_gym.envs.config import config_root, load_env_config
from washout_gym.envs.config.paths import portable_path, resolve_path
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.util.errors import CheckpointError, ConfigError
from washout_gym.envs.washout_env import WashoutTuningEnv

REPO = Path(__file__).resolve().parents[1]
TINY = {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]}, "max_episode_steps": 16}


def test_working_directory_never_shadows_the_shipped_library(tmp_path: Path,
                                                             monkeypatch) -> None:
    decoy = {"name": "decoy", "library_seed": 1, "synthetic_dt_s": 0.01, "recordings": {},
             "aircraft": {}, "families": {}}
    (tmp_path / "scenarios.yaml").write_text(yaml.safe_dump(decoy), encoding="utf-8")
    (tmp_path / "env").mkdir()
    (tmp_path / "env" / "spms.yaml").write_text("name: decoy\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    # the shipped env config names `scenarios.yaml`: relative to itself, i.e. the shipped one
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]})
    assert env.cfg.scenario_config == "pkg:scenarios.yaml"
    assert "steps-surge-s0" in env.scenario_names
    import gymnasium as gym

    assert gym.make("washout_gym.envs:SPMSWashout-v0").unwrapped.cfg.name == "spms"
    # a name on the command line / in code that exists in both places is an error, not a pick
    with pytest.raises(ConfigError, match=r"ambiguous.*'\./scenarios\.yaml'.*"
                                          r"'pkg:scenarios\.yaml'"):
        ScenarioLibrary.from_config("scenarios.yaml")
    with pytest.raises(ConfigError, match="ambiguous"):
        load_env_config("env/spms.yaml")
    assert len(ScenarioLibrary.from_config("pkg:scenarios.yaml")) > 100
    assert len(ScenarioLibrary.from_config("./scenarios.yaml")) == 0  # explicitly the decoy


def test_relative_paths_in_a_file_are_relative_to_it(tmp_path: Path, monkeypatch) -> None:
    cfgdir = tmp_path / "mine"
    cfgdir.mkdir()
    washout = yaml.safe_load((config_root() / "washout" / "reference_spms.yaml").read_text())
    washout["name"] = "my-set"
    (cfgdir / "my_washout.yaml").write_text(yaml.safe_dump(washout), encoding="utf-8")
    env = yaml.safe_load((config_root() / "env" / "spms.yaml").read_text())
    env["reference"] = "my_washout.yaml"
    (cfgdir / "env.yaml").write_text(yaml.safe_dump(env), encoding="utf-8")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    cfg = load_env_config(cfgdir / "env.yaml")
    assert cfg.reference.name == "my-set"
    # shipped names still resolve from a user's file (none of that name beside it)
    assert cfg.sim.spms.source == "pkg:spms.yaml"
    assert cfg.scenario_config == "pkg:scenarios.yaml"
    env["reference"] = "missing.yaml"
    (cfgdir / "bad.yaml").write_text(yaml.safe_dump(env), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.yaml: key 'reference'.*missing\.yaml.*not "
                                          r"found.*relative to .*mine"):
        load_env_config(cfgdir / "bad.yaml")
    with pytest.raises(ConfigError, match="no shipped config"):
        resolve_path("pkg:../pyproject.toml")


def test_writer_form_of_paths(tmp_path: Path) -> None:
    assert portable_path(config_root() / "env" / "spms.yaml", tmp_path) == "pkg:env/spms.yaml"
    (tmp_path / "a").mkdir()
    f = tmp_path / "a" / "x.yaml"
    f.write_text("x: 1\n")
    assert portable_path(f, tmp_path / "run") == "../a/x.yaml"


def _washout_copy(path: Path, name: str) -> Path:
    data = yaml.safe_load((config_root() / "washout" / "reference_spms.yaml").read_text())
    data["name"] = name
    data["translational"]["x"]["gain"] = 0.3
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _train_residual(base: Path) -> Path:
    from washout_gym.train.learning.training import read_train_config, train

    (base / "tuned").mkdir(parents=True)
    _washout_copy(base / "tuned" / "washout.yaml", "tuned-here")
    cfg = {"algo": "ppo", "seed": 0, "total_timesteps": 32, "n_envs": 2,
           "env": {"config": "env/spms.yaml",
                   "overrides": {**TINY, "reference": "tuned/washout.yaml"}},
           "policy": {"net_arch": [8]},
           "hyperparameters": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
           "normalize_reward": True,
           "evaluation": {"split": "validation", "every_steps": 1000, "max_scenarios": 1},
           "output": str(base / "run")}
    (base / "train.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
    train(read_train_config(base / "train.yaml"), progress=False)
    return base / "run"


def test_run_metadata_relative_with_hashes_moved_and_substituted(tmp_path: Path,
                                                                 monkeypatch) -> None:
    run = _train_residual(tmp_path / "a")
    meta = json.loads((run / "env.json").read_text())
    assert meta["env"]["config"] == "pkg:env/spms.yaml"
    assert meta["env"]["overrides"]["reference"] == "../tuned/washout.yaml"
    assert meta["env"]["files"]["reference"]["path"] == "../tuned/washout.yaml"
    assert re.fullmatch(r"[0-9a-f]{64}", meta["env"]["files"]["reference"]["sha256"])
    env_block = yaml.safe_load((run / "config.yaml").read_text())["env"]
    assert env_block["overrides"]["reference"] == "../tuned/washout.yaml"
    assert str(tmp_path) not in (run / "env.json").read_text()  # no machine path
    # the run folder and its tuned set moved together: still found, from any directory
    moved = tmp_path / "moved"
    shutil.move(str(tmp_path / "a"), str(moved))
    monkeypatch.chdir(tmp_path)
    # a decoy at the path the reference had relative to the old working directory is ignored
    (tmp_path / "tuned").mkdir()
    _washout_copy(tmp_path / "tuned" / "washout.yaml", "decoy")
    agent = load_agent(f"ppo:{moved / 'run'}")
    ref = agent.env_spec["overrides"]["reference"]
    assert Path(ref) == (moved / "tuned" / "washout.yaml").resolve()
    # substituted: same path, other content
    _washout_copy(moved / "tuned" / "washout.yaml", "substituted")
    with pytest.raises(CheckpointError, match=r"'reference'.*changed or substituted"):
        load_agent(f"ppo:{moved / 'run'}")
    # moved away from the run folder: an error naming it, never the decoy
    (moved / "tuned" / "washout.yaml").unlink()
    with pytest.raises(CheckpointError, match=r"reference.*not found.*moved"):
        load_agent(f"ppo:{moved / 'run'}")


def test_old_run_metadata_without_hashes(tmp_path: Path) -> None:
    run = _train_residual(tmp_path / "a")
    meta = json.loads((run / "env.json").read_text())
    meta["env"].pop("files")
    meta["env"]["overrides"]["reference"] = "runs/experiment/tuned/washout.yaml"
    (run / "env.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="without content hashes"):
        load_agent(f"ppo:{run}")


def test_residual_config_needs_its_tuned_reference(tmp_path: Path) -> None:
    from washout_gym.train.learning.training import read_train_config

    with pytest.raises(ConfigError, match=r"reference_from_tuning.*washout-gym experiment"):
        read_train_config("train/ppo_residual.yaml")
    washout = _washout_copy(tmp_path / "washout.yaml", "tuned")
    cfg = read_train_config("train/ppo_residual.yaml", tuned_reference=str(washout))
    assert cfg.env.build().reference.name == "tuned"
    # the plain config ignores a tuned reference it did not ask for
    assert read_train_config("train/ppo.yaml", tuned_reference=str(washout)
                             ).env.build().reference.name != "tuned"


MACHINE_PATH = re.compile("|".join([r"(?<![\w.~-])/" + d + r"/" for d in
                                    ("work", "home", "root", "tmp", "Users", "mnt")]) +
                          r"|\b[A-Z]:\\\\")


def test_committed_files_carry_no_machine_paths() -> None:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    bad = []
    for name in out.splitlines():
        p = REPO / name
        if not p.is_file() or p.suffix in (".png", ".npz", ".zip") or p == Path(__file__):
            continue
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for i, line in enumerate(text.splitlines(), start=1):
            if MACHINE_PATH.search(line):
                bad.append(f"{name}:{i}: {line.strip()[:120]}")
    assert not bad, "machine-specific paths in committed files:\n" + "\n".join(bad)


def test_the_pattern_finds_machine_paths() -> None:
    for s in ("from /work/main/configs/x.yaml", "/home/me/run", "C:\\\\Users\\\\x",
              "path: /tmp/pytest-1/run"):
        assert MACHINE_PATH.search(s), s
    for s in ("pkg:env/spms.yaml", "../tuned/washout.yaml", "runs/experiment/tmp/x",
              "https://example.org/home/x"):
        assert not MACHINE_PATH.search(s), s


def test_an_implicit_default_is_the_shipped_config(tmp_path: Path, monkeypatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """A file named like a shipped config in the working directory does not make a command
    the user gave no config name ambiguous: the implicit default is the shipped one (the
    ambiguity error is for names the user typed)."""
    from washout_gym.train.commands.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "scenarios.yaml").write_text("not: a scenarios config\n")
    assert main(["scenarios", "list", "--split", "heldout"]) == 0
    assert len(capsys.readouterr().out.splitlines()) > 100      # the shipped held-out split
    assert main(["scenarios", "--config", "scenarios.yaml", "list"]) == 2
    assert "ambiguous" in capsys.readouterr().err
