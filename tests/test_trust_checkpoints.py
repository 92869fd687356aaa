"""Checkpoints are data: a crafted checkpoint cannot run code when an agent is loaded, the
normalisation statistics travel inside the checkpoint as arrays, and a checkpoint is one atomic
file (agents/checkpoint.py, agents/sb3.py)."""

from __future__ import annotations

import base64
import json
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from washout_gym.agents import load_agent
from washout_gym.agents.checkpoint import (
    NormalizationStats,
    load_model,
    read_checkpoint,
    save_checkpoint,
)
from washout_gym.agents.sb3 import SB3Agent
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.reading import read_limits
from washout_gym.train.commands.cli import main

TINY = {"scenarios": {"names": ["steps-surge-s0"]}, "max_episode_steps": 4}


class Payload:
    """Unpickling this writes a marker file: proof that code from a checkpoint ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.system, (f"echo pwned > {self.marker}",))


def _evil(marker: Path) -> str:
    return base64.b64encode(pickle.dumps(Payload(marker))).decode()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real run folder: a tiny PPO model with VecNormalize statistics and env.json."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from washout_gym.envs.config.env import load_env_config
    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    run = tmp_path_factory.mktemp("run")
    cfg = load_env_config("env/spms.yaml", **TINY)
    venv = VecNormalize(WashoutSB3VecEnv(2, cfg), norm_obs=False, norm_reward=True)
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=16, n_epochs=1, device="cpu",
                policy_kwargs={"net_arch": [8], "activation_fn": __import__("torch").nn.Tanh})
    model.learn(16)
    agent = SB3Agent(model, "ppo", action_names=tuple(p.name for p in cfg.action),
                     env_spec={"config": "env/spms.yaml", "overrides": TINY},
                     stats=NormalizationStats.of(venv))
    agent.save(run / "best.zip")
    return run


def _rewrite_data(src: Path, dst: Path, change: Any) -> None:
    """Copy a checkpoint, passing its ``data`` JSON through ``change(dict) -> None``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            raw = zin.read(info.filename)
            if info.filename == "data":
                data = json.loads(raw)
                change(data)
                raw = json.dumps(data).encode()
            zout.writestr(info.filename, raw)


def _copy_run(run_dir: Path, tmp: Path) -> Path:
    out = tmp / "run"
    out.mkdir()
    for f in run_dir.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    return out


@pytest.mark.parametrize("field", ["lr_schedule", "clip_range", "policy_class",
                                   "observation_space", "ep_info_buffer"])
def test_pickled_sb3_fields_are_rebuilt_never_unpickled(run_dir: Path, tmp_path: Path,
                                                        field: str) -> None:
    marker = tmp_path / "marker"
    run = _copy_run(run_dir, tmp_path)

    def poison(data: dict[str, Any]) -> None:
        data[field][":serialized:"] = _evil(marker)

    _rewrite_data(run_dir / "best.zip", run / "best.zip", poison)
    agent = load_agent(f"ppo:{run}")
    a, _ = agent.predict(np.zeros(agent.model.observation_space.shape, np.float32))
    assert a.shape == (15,) and np.isfinite(a).all()
    assert not marker.exists(), "code from the checkpoint ran"
    # control: plain SB3 loading of the same file does run it (the payload is live)
    from stable_baselines3 import PPO

    try:  # the field then holds os.system's return value, which SB3 may trip over
        PPO.load(run / "best.zip", device="cpu")
    except Exception:
        pass
    assert marker.exists()


def test_unknown_pickled_field_is_refused_unless_trusted(run_dir: Path, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    run = _copy_run(run_dir, tmp_path)

    def add(data: dict[str, Any]) -> None:
        data["custom_hook"] = {":type:": "<class 'x'>", ":serialized:": _evil(marker)}

    _rewrite_data(run_dir / "best.zip", run / "best.zip", add)
    with pytest.raises(CheckpointError, match=r"custom_hook.*run code.*--trust-checkpoint"):
        load_agent(f"ppo:{run}")
    assert not marker.exists()
    # the command line says the same, without a traceback, and runs nothing
    rc = main(["evaluate", "--agents", f"ppo:{run}", "--scenarios", "steps-surge-s0",
               "--output", str(tmp_path / "eval"), "--no-plots", "--no-progress"])
    assert rc == 2 and not marker.exists()
    # trusting the file is an explicit decision, and then SB3 unpickles as it would itself
    load_agent(f"ppo:{run}", trust_checkpoint=True)
    assert marker.exists()


def test_old_pickled_vecnormalize_is_refused_unless_trusted(run_dir: Path,
                                                            tmp_path: Path, capsys) -> None:
    marker = tmp_path / "marker"
    run = _copy_run(run_dir, tmp_path)

    def drop_stats(src: Path, dst: Path) -> None:  # a checkpoint of an older washout-gym
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
            for info in zin.infolist():
                if not info.filename.startswith("washout_gym/"):
                    zout.writestr(info.filename, zin.read(info.filename))

    drop_stats(run_dir / "best.zip", run / "best.zip")
    (run / "best_vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    with pytest.raises(CheckpointError, match=r"best_vecnormalize\.pkl.*pickle.*refused"):
        load_agent(f"ppo:{run}")
    assert main(["evaluate", "--agents", f"ppo:{run}", "--scenarios", "steps-surge-s0",
                 "--output", str(tmp_path / "eval"), "--no-plots", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "best_vecnormalize.pkl" in err and "Traceback" not in err
    assert not marker.exists()


def test_checkpoint_members_checked_before_reading(run_dir: Path, tmp_path: Path) -> None:
    src = run_dir / "best.zip"
    extra = tmp_path / "extra.zip"
    extra.write_bytes(src.read_bytes())
    with zipfile.ZipFile(extra, "a") as zf:
        zf.writestr("evil.pkl", b"x")
    with pytest.raises(CheckpointError, match=r"member 'evil\.pkl' is not allowed"):
        read_checkpoint(extra)
    # a member declaring more bytes than allowed is refused before it is decompressed
    with read_limits(array_bytes=1000), pytest.raises(CheckpointError,
                                                      match=r"declares \d+ bytes.*array_bytes"):
        read_checkpoint(src)
    dup = tmp_path / "dup.zip"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dup, "w") as zout:
        for info in zin.infolist():
            raw = zin.read(info.filename)
            if info.filename == "data":
                raw = raw.rstrip()[:-1] + b', "verbose": 1, "verbose": 2}'
            zout.writestr(info.filename, raw)
    with pytest.raises(CheckpointError, match="duplicate key 'verbose'"):
        read_checkpoint(dup)


def test_statistics_inside_the_checkpoint_as_arrays(run_dir: Path) -> None:
    z = run_dir / "best.zip"
    with zipfile.ZipFile(z) as zf:
        names = zf.namelist()
    assert "washout_gym/vecnormalize/ret_var.npy" in names
    assert not any(n.endswith(".pkl") for n in names)
    assert not list(run_dir.glob("*.pkl"))
    agent = load_agent(f"ppo:{run_dir}")
    assert isinstance(agent, SB3Agent) and agent.stats is not None
    assert agent.stats.norm_reward and not agent.stats.norm_obs
    # plain SB3 still reads the file
    from stable_baselines3 import PPO

    assert PPO.load(z, device="cpu").num_timesteps == agent.model.num_timesteps


def test_a_failed_save_leaves_the_old_checkpoint(run_dir: Path, tmp_path: Path) -> None:
    model, contents = load_model(run_dir / "best.zip", "ppo")
    target = tmp_path / "last.zip"
    save_checkpoint(model, target, contents.stats)
    before = target.read_bytes()

    class Broken:
        def save(self, path: Any) -> None:
            Path(path).write_bytes(b"PK half a zip")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(Broken(), target, contents.stats)
    assert target.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp-*"))


def test_off_policy_replay_buffer_inside_last_checkpoint(tmp_path: Path) -> None:
    from washout_gym.train.learning.training import read_train_config, train

    cfg = read_train_config({
        "algo": "sac", "total_timesteps": 48, "n_envs": 2, "output": str(tmp_path / "run"),
        "env": {"config": "env/spms.yaml", "overrides": TINY},
        "policy": {"net_arch": [8]},
        "hyperparameters": {"learning_starts": 8, "batch_size": 8, "buffer_size": 200},
        "normalize_reward": True,
        "evaluation": {"split": "validation", "every_steps": 1000, "max_scenarios": 1},
        "checkpoint_every_steps": 1000})
    train(cfg, progress=False)
    contents = read_checkpoint(tmp_path / "run" / "last.zip")
    assert contents.has_replay_buffer and contents.stats is not None
    assert not list((tmp_path / "run").glob("*.pkl"))
    pos = contents.meta["replay_buffer"]["pos"]
    more = read_train_config({**cfg.to_dict(), "total_timesteps": 64})
    res = train(more, resume=True, progress=False)
    assert res.num_timesteps >= 64 and pos > 0


def test_agent_names_are_printable() -> None:
    with pytest.raises(CheckpointError, match=r"control character.*\\x1b"):
        load_agent("\x1b[2Jwipe=reference")
    with pytest.raises(CheckpointError, match="agent name"):
        SB3Agent(None, "ppo", name="\x1b]0;title\x07")


@pytest.mark.filterwarnings("ignore:Detected pickle protocol", "ignore:Duplicate name")
def test_weights_are_read_without_pickle(run_dir: Path, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    run = _copy_run(run_dir, tmp_path)
    with zipfile.ZipFile(run_dir / "best.zip") as zin, \
            zipfile.ZipFile(run / "best.zip", "w") as zout:
        for info in zin.infolist():
            raw = zin.read(info.filename)
            if info.filename == "policy.pth":
                raw = pickle.dumps(Payload(marker))  # a pickle where tensors belong
            zout.writestr(info.filename, raw)
    with pytest.raises(CheckpointError, match="could not be loaded"):
        load_agent(f"ppo:{run}")
    assert not marker.exists()
    # an archive naming a member twice is refused (which copy would be read?)
    with zipfile.ZipFile(run / "best.zip", "a") as zf:
        zf.writestr("data", b"{}")
    with pytest.raises(CheckpointError, match="more than once"):
        read_checkpoint(run / "best.zip")
