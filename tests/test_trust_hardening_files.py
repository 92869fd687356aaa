"""Issue 17, classes 2 and 4: data files that were not strict, and numbers that were not what
they look like. Each test hands washout-gym a crafted file (or value) and asserts the clear
refusal: a context agent with a misspelt key, numbers as strings or weights that overflow; an
SB3 checkpoint declaring a huge network; PEP 515 underscores in CSV numbers; reward weights
that make the reward non-finite; ``$WASHOUT_GYM_LIMITS=file_bytes=inf``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from washout_gym.agents.context import ContextAgent
from washout_gym.envs.config import load_env_config
from washout_gym.envs.cue_features import N_FEATURES
from washout_gym.envs.scenarios import read_recording
from washout_gym.envs.util.errors import CheckpointError, ConfigError, InputError, ScenarioError
from washout_gym.envs.util.reading import parse_float

HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s"


def _names() -> tuple[str, ...]:
    return tuple(p.name for p in load_env_config("pkg:env/spms.yaml").action)


@pytest.fixture()
def context_file(tmp_path: Path) -> Path:
    names = _names()
    rng = np.random.default_rng(0)
    agent = ContextAgent(np.zeros((2, len(names))), ["a", "b"],
                         [(rng.normal(size=(4, N_FEATURES)), np.zeros(4)),
                          (rng.normal(size=(2, 4)), np.zeros(2))], names,
                         default="a", warmup_steps=3, hold_steps=50, margin=0.2,
                         env_spec={"config": "pkg:env/spms.yaml", "overrides": {}})
    return agent.save(tmp_path / "context.json")


def _edit(path: Path, fn) -> Path:
    data = json.loads(path.read_text(encoding="utf-8"))
    fn(data)
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_strict_context_agent_loads_intact(context_file: Path) -> None:
    agent = ContextAgent.load(context_file)
    assert agent.hold_steps == 50 and agent.warmup_steps == 3


def test_strict_context_agent_misspelt_key_is_refused(context_file: Path) -> None:
    def misspell(d: dict) -> None:
        d["hold_step"] = d.pop("hold_steps")
    _edit(context_file, misspell)
    with pytest.raises(CheckpointError, match=r"unknown key\(s\) \['hold_step'\]"):
        ContextAgent.load(context_file)


def test_strict_context_agent_numbers_as_strings_are_refused(context_file: Path) -> None:
    _edit(context_file, lambda d: d["layers"][0]["bias"].__setitem__(0, "0.5"))
    with pytest.raises(CheckpointError, match=r"layers\[0\]\.bias: value '0.5'.*not a string"):
        ContextAgent.load(context_file)


def test_strict_context_agent_vectors_as_strings_are_refused(context_file: Path) -> None:
    _edit(context_file, lambda d: d["vectors"][1].__setitem__(0, "0"))
    with pytest.raises(CheckpointError, match="'vectors': value '0'"):
        ContextAgent.load(context_file)


def test_strict_context_agent_booleans_are_not_numbers(context_file: Path) -> None:
    _edit(context_file, lambda d: d["layers"][1]["bias"].__setitem__(0, True))
    with pytest.raises(CheckpointError, match="value True"):
        ContextAgent.load(context_file)


def test_strict_context_agent_overflowing_weights_are_refused(context_file: Path) -> None:
    # finite weights whose logits overflow: NaN probabilities, argmax would fly vector 0
    _edit(context_file, lambda d: d["layers"][1].__setitem__(
        "weight", [[1e308] * 4, [-1e308] * 4]))
    with pytest.raises(CheckpointError, match="logits"):
        ContextAgent.load(context_file)


def test_strict_context_agent_overflowing_single_layer_is_refused(context_file: Path) -> None:
    def one_layer(d: dict) -> None:
        d["layers"] = [{"weight": [[1e308] * N_FEATURES, [-1e308] * N_FEATURES],
                        "bias": [0.0, 0.0]}]
    _edit(context_file, one_layer)
    with pytest.raises(CheckpointError, match="not finite on a probe input"):
        ContextAgent.load(context_file)


# -- SB3 checkpoints: the declared architecture is bounded and checked before building ---------

@pytest.fixture(scope="module")
def tiny_ppo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import gymnasium as gym
    from stable_baselines3 import PPO

    path = tmp_path_factory.mktemp("sb3") / "tiny.zip"
    PPO("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"net_arch": [8]}, n_steps=64,
        batch_size=64, device="cpu").save(path)
    return path


def _with_net_arch(src: Path, dst: Path, net_arch: object) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            raw = zin.read(info.filename)
            if info.filename == "data":
                data = json.loads(raw)
                data["policy_kwargs"] = {"net_arch": net_arch}
                raw = json.dumps(data).encode()
            zout.writestr(info.filename, raw)
    return dst


def test_strict_sb3_net_arch_must_match_the_stored_weights(tiny_ppo: Path,
                                                           tmp_path: Path) -> None:
    from washout_gym.agents.checkpoint import load_model

    load_model(tiny_ppo, "ppo")  # intact: loads
    bomb = _with_net_arch(tiny_ppo, tmp_path / "bomb.zip", [4096, 4096])
    assert bomb.stat().st_size < 100_000
    t0 = time.perf_counter()
    with pytest.raises(CheckpointError, match=r"width\(s\) \[4096\] that no weight matrix"):
        load_model(bomb, "ppo")
    assert time.perf_counter() - t0 < 5.0  # refused before anything was built


@pytest.mark.parametrize("net_arch", [[8192, 8192], [8] * 100, {"pi": [8], "vf": [10 ** 9]},
                                      ["8"], [True]])
def test_strict_sb3_net_arch_is_bounded(tiny_ppo: Path, tmp_path: Path,
                                        net_arch: object) -> None:
    from washout_gym.agents.checkpoint import load_model

    bomb = _with_net_arch(tiny_ppo, tmp_path / "bomb.zip", net_arch)
    with pytest.raises(CheckpointError, match="net_arch .* is not allowed"):
        load_model(bomb, "ppo")


# -- numbers -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text", ["1_5", "1_000.0", "\u0661\u0662", " 1", "1 ", "", "0x10"])
def test_strict_numbers_parse_float_refuses(text: str) -> None:
    with pytest.raises(ValueError):
        parse_float(text)


@pytest.mark.parametrize("text,value", [("-1.5", -1.5), ("2e-3", 2e-3), (".5", 0.5),
                                        ("+3", 3.0), ("1E3", 1000.0)])
def test_strict_numbers_parse_float_reads(text: str, value: float) -> None:
    assert parse_float(text) == value


def _recording(tmp_path: Path, rows: list[str], params: str = "") -> Path:
    p = tmp_path / "flight.csv"
    head = f"# params: {params}\n" if params else ""
    p.write_text(head + HEADER + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return p


def _level_rows(n: int = 1201, dt: float = 0.02, fx: str | None = None) -> list[str]:
    return [f"{i * dt:.4f},{fx if (fx and i == 7) else '0.1'},0,-9.81,0,0,0" for i in range(n)]


def test_strict_numbers_csv_underscore_is_refused(tmp_path: Path) -> None:
    read_recording(_recording(tmp_path, _level_rows()))  # intact: reads
    with pytest.raises(ScenarioError, match=r"line 9, column 'fx_m_s2': value '1_5' is not a "
                                            r"number"):
        read_recording(_recording(tmp_path, _level_rows(fx="1_5")))


def test_strict_numbers_pose_file_underscore_is_refused(tmp_path: Path) -> None:
    from washout_gym.train.diagnostics.kinematics_report import read_poses_csv

    p = tmp_path / "poses.csv"
    p.write_text("x,y,z,phi,theta,psi\n0,0,0,0,0,0\n0_1,0,0,0,0,0\n", encoding="utf-8")
    with pytest.raises(InputError, match="line 3: x = '0_1' is not a number"):
        read_poses_csv(p)


@pytest.mark.parametrize("key,value", [("perceived_error", 1e308), ("envelope_hit", 1e7),
                                       ("channel_weights", [1e308, 1, 1, 1, 1, 1]),
                                       ("stroke_violation", float("inf"))])
def test_strict_reward_weights_are_bounded(key: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f"reward.{key}"):
        load_env_config("pkg:env/spms.yaml", reward={key: value})


def test_strict_reward_largest_weights_keep_the_reward_finite() -> None:
    from washout_gym.envs.config.env import MAX_REWARD_WEIGHT
    from washout_gym.envs.washout_env import WashoutTuningEnv

    top = MAX_REWARD_WEIGHT
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]}, max_episode_steps=4,
                           reward={"perceived_error": top, "channel_weights": [top] * 6,
                                   "envelope_hit": top, "guard_activation": top,
                                   "stroke_violation": top, "action_change": top})
    env.reset(seed=0)
    total = 0.0
    for _ in range(4):
        _, r, term, trunc, _ = env.step(np.ones(env.action_space.shape, np.float32))
        total += float(r)
        if term or trunc:
            break
    assert np.isfinite(total)


@pytest.mark.parametrize("value", ["inf", "1e400", "nan", "1_000", "-1", "1.5"])
def test_strict_limits_env_var_refuses_non_limits(value: str) -> None:
    code = ("from washout_gym.envs.util.reading import current_limits\n"
            "from washout_gym.envs.util.errors import ConfigError\n"
            "try:\n    current_limits()\nexcept ConfigError as e:\n    print('REFUSED', e)\n")
    env = {**os.environ, "WASHOUT_GYM_LIMITS": f"file_bytes={value}"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Traceback" not in out.stderr
    assert out.stdout.startswith("REFUSED") and "POSITIVE_INTEGER" in out.stdout


@pytest.mark.parametrize("text", ["1_0", "0:1", "0x1"])
def test_strict_numbers_yaml_config_underscore_or_base_is_refused(tmp_path: Path,
                                                                   text: str) -> None:
    # YAML 1.1 reads 1_0 as 10, 0:1 as 1 (base 60), 0x1 as 1: here they stay text, refused
    cfg = tmp_path / "env.yaml"
    src = (Path(__file__).resolve().parents[1] / "configs" / "env" / "spms.yaml")
    text_cfg = src.read_text(encoding="utf-8").replace("  perceived_error: 1.0",
                                                       f"  perceived_error: {text}")
    assert text in text_cfg
    cfg.write_text(text_cfg, encoding="utf-8")  # its relative names: the shipped configs
    with pytest.raises(ConfigError, match="reward.perceived_error"):
        load_env_config(cfg)


def test_strict_numbers_yaml_reads_numbers_as_they_look() -> None:
    from washout_gym.envs.util.reading import parse_yaml

    data = parse_yaml("a: 010\nb: 1e-3\nc: -.5\nd: .inf\n", "<t>", ConfigError)
    assert data == {"a": 10, "b": 1e-3, "c": -0.5, "d": float("inf")}


def test_strict_static_agent_action_as_strings_is_refused(tmp_path: Path) -> None:
    from washout_gym.agents import StaticAgent

    names = _names()
    path = StaticAgent([0.0] * len(names), names, name="t",
                       env_spec={"config": "pkg:env/spms.yaml", "overrides": {}}
                       ).save(tmp_path / "best.json")
    StaticAgent.load(path)
    _edit(path, lambda d: d["action"].__setitem__(0, "0.5"))
    with pytest.raises(CheckpointError, match="'action': value '0.5'"):
        StaticAgent.load(path)
