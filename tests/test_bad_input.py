"""Bad input, tried deliberately: every case gets a clear washout-gym error that names what was
wrong (or, for out-of-range actions, the documented clipping), never a bare traceback from
deep inside numpy, yaml, zipfile or pickle.

Actions (NaN, inf, shape, dtype, range), step before reset, env overrides and config keys,
wrong types and out-of-range values, a geometry that cannot reach neutral, recordings
(corrupt, truncated, empty, mis-unit), scenario names, checkpoints (missing, corrupt).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

from washout_gym.envs.config import config_root, load_spms
from washout_gym.envs.config.env import load_env_config
from washout_gym.envs.scenarios.recordings import read_recording
from washout_gym.envs.util.errors import (
    ActionError,
    CheckpointError,
    ConfigError,
    ScenarioError,
    WashoutGymError,
)
from washout_gym.envs.vector_env import WashoutTuningVectorEnv
from washout_gym.envs.washout_env import WashoutTuningEnv

ENV_ID = "washout_gym.envs:SPMSWashout-v0"
TINY: dict[str, Any] = {"scenarios": {"names": ["steps-surge-s0"]}, "max_episode_steps": 4}


@pytest.fixture(scope="module")
def env() -> WashoutTuningEnv:
    e = WashoutTuningEnv(**TINY)
    e.reset(seed=0)
    return e


# ---------------------------------------------------------------------------------------------
# Actions
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("bad, match", [
    (np.full(15, np.nan, np.float32), "non-finite"),
    (np.r_[np.zeros(14), np.inf].astype(np.float32), r"non-finite.*tilt_rate_max"),
    (np.r_[-np.inf, np.zeros(14)], r"non-finite.*gain_x"),
    (np.zeros(14, np.float32), r"shape \(14,\), expected \(15,\)"),
    (np.zeros((1, 15), np.float32), "shape"),
    (np.zeros((15, 1), np.float32), "shape"),
    (np.float32(0.0), "shape"),
    (np.array(["0.1"] * 15), "real numbers"),
    (np.zeros(15, dtype=complex), "real numbers"),
    (np.array([None] * 15), "real numbers"),
    ("0.5", "array of 15 floats"),
    (None, "array of 15 floats"),
    ([0.0] * 16, "shape"),
])
def test_malformed_actions_raise_action_error(env: WashoutTuningEnv, bad: Any,
                                             match: str) -> None:
    with pytest.raises(ActionError, match=match):
        env.step(bad)


def test_malformed_action_leaves_the_episode_usable(env: WashoutTuningEnv) -> None:
    env.reset(seed=0)
    with pytest.raises(ActionError):
        env.step(np.full(15, np.nan))
    obs, reward, *_ = env.step(np.zeros(15, np.float32))
    assert np.isfinite(obs).all() and np.isfinite(reward)


def test_out_of_range_actions_are_clipped_and_counted() -> None:
    a = np.zeros(15, np.float32)
    a[:3] = [5.0, -2.0, 1.0 + 1e-3]
    clipped = np.clip(a, -1, 1)
    e1, e2 = WashoutTuningEnv(**TINY), WashoutTuningEnv(**TINY)
    e1.reset(seed=0)
    e2.reset(seed=0)
    o1, r1, *_, i1 = e1.step(a)
    o2, r2, *_, i2 = e2.step(clipped)
    assert i1["clipped_actions"] == 3 and i2["clipped_actions"] == 0
    # clipping happens before anything else: the clipped action is the action taken
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2
    # integer actions are accepted as numbers
    e1.step(np.zeros(15, dtype=np.int64))


def test_vector_env_actions() -> None:
    venv = WashoutTuningVectorEnv(2, **TINY)
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.zeros((2, 15), np.float32))
    venv.reset(seed=0)
    with pytest.raises(ActionError, match=r"shape \(15,\), expected \(2, 15\)"):
        venv.step(np.zeros(15, np.float32))
    bad = np.zeros((2, 15), np.float32)
    bad[1, 3] = np.nan
    with pytest.raises(ActionError, match="omega_x"):
        venv.step(bad)
    big = np.zeros((2, 15), np.float32)
    big[0] = 3.0
    *_, info = venv.step(big)
    assert info["clipped_actions"].tolist() == [15, 0]


# ---------------------------------------------------------------------------------------------
# Order of calls
# ---------------------------------------------------------------------------------------------

def test_step_before_reset() -> None:
    raw = WashoutTuningEnv(**TINY)
    with pytest.raises(RuntimeError, match="before reset"):
        raw.step(np.zeros(15, np.float32))
    made = gym.make(ENV_ID, **TINY)
    with pytest.raises(gym.error.ResetNeeded):
        made.step(np.zeros(15, np.float32))


def test_step_after_episode_end_needs_reset() -> None:
    e = WashoutTuningEnv(**TINY)
    e.reset(seed=0)
    for _ in range(4):
        *_, trunc, _ = e.step(np.zeros(15, np.float32))
    assert trunc
    with pytest.raises(RuntimeError, match="call reset"):
        e.step(np.zeros(15, np.float32))


# ---------------------------------------------------------------------------------------------
# Env overrides and config files
# ---------------------------------------------------------------------------------------------

def test_unknown_override_is_config_error_and_type_error() -> None:
    with pytest.raises(ConfigError, match=r"'sim_dt'.*allowed: .*'sim'") as info:
        WashoutTuningEnv(sim_dt=0.01)
    assert isinstance(info.value, TypeError)  # a keyword the constructor does not take
    with pytest.raises(ConfigError, match="frameskip"):
        gym.make(ENV_ID, frameskip=4)
    with pytest.raises(ConfigError, match="render_mode"):
        WashoutTuningEnv(render_mode="ansi", **TINY)
    with pytest.raises(ScenarioError, match=r"unknown reset option.*'scenari'"):
        WashoutTuningEnv(**TINY).reset(options={"scenari": "x"})


@pytest.mark.parametrize("override, match", [
    ({"sim": {"dtt": 0.01}}, r"sim\.dtt"),                       # unknown nested key
    ({"reward": {"stroke": 1.0}}, r"reward\.stroke"),
    ({"scenarios": {"split": "test"}}, r"scenarios\.split.*'train'"),
    ({"sim": {"limit_method": "approx"}}, r"sim\.limit_method.*'exact'"),
    ({"sim": {"base": "stewart"}}, r"sim\.base"),
    ({"sim": {"dt": "0.01"}}, r"sim\.dt.*a number"),             # wrong type
    ({"sim": {"stroke_guard": "yes"}}, r"sim\.stroke_guard.*true or false"),
    ({"sim": {"dt": -0.01}}, r"sim\.dt"),                        # out of range
    ({"sim": {"dt": float("nan")}}, r"sim\.dt.*finite"),
    ({"sim": {"servo_bandwidth": 0.0}}, r"sim\.servo_bandwidth"),
    ({"sim": {"pilot_head_m": [0, 0]}}, r"sim\.pilot_head_m.*3 numbers"),
    ({"decision_interval": 0.015}, r"decision_interval.*whole multiple"),
    ({"decision_interval": True}, r"decision_interval"),
    ({"max_episode_steps": -1}, r"max_episode_steps"),
    ({"max_episode_steps": 2.5}, r"max_episode_steps.*integer"),
    ({"reward": {"stroke_violation": -1.0}}, r"reward\.stroke_violation"),
    ({"reward": {"channel_weights": [1.0] * 5}}, r"channel_weights.*6 numbers"),
    ({"terminate_on": ["crash"]}, r"terminate_on"),
    ({"scenarios": {"names": "steps-surge-s0"}}, r"scenarios\.names.*list"),
    ({"action": {"gain_w": {"low": 0.1, "high": 1.0}}}, r"action\.gain_w"),
    ({"action": {"gain_x": {"low": 0.9, "high": 1.0}}}, r"contain the reference"),
    ({"action": {"omega_x": {"low": 0.0, "high": 5.0, "log": True}}}, r"log scale|omega_x"),
    ({"action": {}}, r"at least one"),
    ({"sim": {"spms": "no/such.yaml"}}, r"not found"),
    ({"sim": 3}, r"'sim'.*mapping"),
])
def test_bad_overrides_name_the_key(override: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_env_config("env/spms.yaml", **override)


def _write_yaml(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _shipped(name: str) -> dict[str, Any]:
    return yaml.safe_load((config_root() / name).read_text(encoding="utf-8"))


def test_bad_config_files(tmp_path: Path) -> None:
    env = _shipped("env/spms.yaml")
    with pytest.raises(ConfigError, match="bogus"):
        load_env_config(_write_yaml(tmp_path / "a.yaml", {**env, "bogus": 1}))
    with pytest.raises(ConfigError, match="missing key 'reference'"):
        load_env_config(_write_yaml(tmp_path / "b.yaml",
                                    {k: v for k, v in env.items() if k != "reference"}))
    (tmp_path / "c.yaml").write_text("sim: [unclosed\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_env_config(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("- a\n- list\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_env_config(tmp_path / "d.yaml")
    (tmp_path / "e.yaml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="cannot read|not valid|not UTF-8"):
        load_env_config(tmp_path / "e.yaml")
    (tmp_path / "f.yaml").write_text("", encoding="utf-8")
    with pytest.raises(ConfigError, match="mapping"):
        load_env_config(tmp_path / "f.yaml")
    with pytest.raises(ConfigError, match="not found"):
        load_env_config(tmp_path / "missing.yaml")


def test_geometry_that_cannot_reach_neutral(tmp_path: Path) -> None:
    spms = _shipped("spms.yaml")
    # every neutral leg is 10.60 ft: a stroke of [11, 13.58] ft cannot hold the neutral pose
    spms["geometry"]["leg_min"] = 11.0
    p = _write_yaml(tmp_path / "short.yaml", spms)
    with pytest.raises(ConfigError, match=r"neutral pose puts leg\(s\) \[1, 2, 3, 4, 5, 6\]"):
        load_spms(p)
    # and the env built on it refuses too, naming the file
    with pytest.raises(ConfigError, match="short.yaml"):
        WashoutTuningEnv(sim={"spms": str(p)}, **TINY)
    spms = _shipped("spms.yaml")
    spms["geometry"]["neutral_height"] = 20.0  # legs far beyond leg_max
    with pytest.raises(ConfigError, match="outside the stroke"):
        load_spms(_write_yaml(tmp_path / "high.yaml", spms))
    spms = _shipped("spms.yaml")
    spms["geometry"]["leg_min"], spms["geometry"]["leg_max"] = 13.58, 8.6
    with pytest.raises(ConfigError, match="must be below"):
        load_spms(_write_yaml(tmp_path / "swapped.yaml", spms))
    spms = _shipped("spms.yaml")
    spms["geometry"]["upper"] = spms["geometry"]["upper"][:5]
    with pytest.raises(ConfigError, match=r"geometry\.upper.*6 rows"):
        load_spms(_write_yaml(tmp_path / "five.yaml", spms))
    spms = _shipped("spms.yaml")
    spms["length_unit"] = "furlong"
    with pytest.raises(ConfigError, match="length_unit"):
        load_spms(_write_yaml(tmp_path / "unit.yaml", spms))


# ---------------------------------------------------------------------------------------------
# Recordings
# ---------------------------------------------------------------------------------------------

HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s\n"


def _rows(n: int = 260, dt: float = 0.1, fz: float = -9.80665, p: float = 0.01) -> str:
    return "".join(f"{i * dt:.3f},0.1,0.0,{fz},{p},0.0,0.0\n" for i in range(n))


def test_a_good_recording_reads(tmp_path: Path) -> None:
    path = tmp_path / "good.csv"
    path.write_text(HEADER + _rows(), encoding="utf-8")
    sc = read_recording(path)
    assert sc.name == "good"


@pytest.mark.parametrize("name, content, match", [
    ("empty.csv", "", "empty"),
    ("blank.csv", "\n\n   \n", "empty"),
    ("header_only.csv", HEADER, "no data|empty|short|rows"),
    ("truncated_row.csv", HEADER + _rows(200) + "20.0,0.1,0.0\n", r"line 202"),
    ("truncated_mid.csv", HEADER + _rows(200)[:-9], r"line 201|columns|short"),
    ("text_value.csv", HEADER + _rows(100) + "10.0,0.1,abc,-9.8,0,0,0\n" + _rows(10),
     r"line 102.*fy"),
    ("nan_value.csv", HEADER + _rows().replace("1.000,0.1,", "1.000,nan,"),
     r"line 12.*fx.*finite|line 12.*finite"),
    ("unknown_unit.csv", HEADER.replace("fz_m_s2", "fz_furlongs"), "unknown unit"),
    ("unknown_col.csv", HEADER.replace("p_rad_s", "roll_rate") + _rows(), "unknown column"),
    ("missing_col.csv", HEADER.replace(",r_rad_s", "") + _rows().replace(",0.0,0.0\n",
                                                                         ",0.0\n"),
     r"missing column.*r"),
    ("short.csv", HEADER + _rows(50), r"shorter|duration|20"),
    ("not_increasing.csv", HEADER + _rows(100) + _rows(160), r"increasing"),
    # mis-unit: specific force in g declared as m/s² (mean fz -1 m/s²: gravity 'missing')
    ("g_as_m_s2.csv", HEADER + _rows(fz=-1.0), r"gravity"),
    # mis-unit: z up (fz = +g)
    ("z_up.csv", HEADER + _rows(fz=9.80665), r"gravity"),
    # mis-unit: rates in deg/s declared as rad/s (600 'rad/s')
    ("deg_as_rad.csv", HEADER + _rows(p=600.0), r"implausible.*p"),
    # mis-unit: force in ft/s² declared as g (-32.2 g)
    ("ft_as_g.csv", HEADER.replace("_m_s2", "_g") + _rows(fz=-32.174), r"implausible"),
    ("binary.csv", "\x00\x01\x02garbage\xff", r"not UTF-8"),
])
def test_bad_recordings_raise_scenario_error(tmp_path: Path, name: str, content: str,
                                             match: str) -> None:
    path = tmp_path / name
    if name == "binary.csv":
        path.write_bytes(b"\x00\x01\x02garbage\xff\xfe")
    else:
        path.write_text(content, encoding="utf-8")
    with pytest.raises(ScenarioError, match=match) as info:
        read_recording(path)
    assert name in str(info.value)  # the message names the file


def test_bad_npz_recordings(tmp_path: Path) -> None:
    good = tmp_path / "good.npz"
    t = np.arange(260) * 0.1
    cols = {"t_s": t, "fx_m_s2": np.zeros_like(t), "fy_m_s2": np.zeros_like(t),
            "fz_m_s2": np.full_like(t, -9.80665), "p_rad_s": np.zeros_like(t),
            "q_rad_s": np.zeros_like(t), "r_rad_s": np.zeros_like(t)}
    np.savez(good, **cols)
    read_recording(good)
    data = good.read_bytes()
    cases = {
        "truncated.npz": data[: len(data) // 2],
        "garbage.npz": b"PK\x03\x04" + b"\x00" * 100,
        "empty.npz": b"",
        "text.npz": b"t_s,fx\n0,1\n",
    }
    for name, blob in cases.items():
        (tmp_path / name).write_bytes(blob)
        with pytest.raises(ScenarioError, match=name):
            read_recording(tmp_path / name)
    np.savez(tmp_path / "ragged.npz", **{**cols, "fx_m_s2": np.zeros(10)})
    with pytest.raises(ScenarioError, match="ragged.npz"):
        read_recording(tmp_path / "ragged.npz")
    np.savez(tmp_path / "mis_unit.npz", **{**cols, "fz_m_s2": np.full_like(t, -1.0)})
    with pytest.raises(ScenarioError, match="gravity"):
        read_recording(tmp_path / "mis_unit.npz")
    with pytest.raises(ScenarioError, match="not found"):
        read_recording(tmp_path / "absent.npz")
    (tmp_path / "x.mat").write_bytes(b"")
    with pytest.raises(ScenarioError, match="unknown recording type"):
        read_recording(tmp_path / "x.mat")


# ---------------------------------------------------------------------------------------------
# Scenario names
# ---------------------------------------------------------------------------------------------

def test_unknown_scenario_name() -> None:
    with pytest.raises(ScenarioError, match="no-such-scenario"):
        WashoutTuningEnv(scenarios={"names": ["no-such-scenario"]})
    e = WashoutTuningEnv(**TINY)
    with pytest.raises(ScenarioError, match="steps-surge-s9"):
        e.reset(options={"scenario": "steps-surge-s9"})
    with pytest.raises(ScenarioError, match="scenario name"):
        e.reset(options={"scenario": 3})
    venv = WashoutTuningVectorEnv(2, **TINY)
    with pytest.raises(ScenarioError, match="2 names"):
        venv.reset(options={"scenario": ["steps-surge-s0"]})


# ---------------------------------------------------------------------------------------------
# Checkpoints
# ---------------------------------------------------------------------------------------------

def test_missing_and_corrupt_checkpoints(tmp_path: Path) -> None:
    from washout_gym.agents import load_agent

    with pytest.raises(CheckpointError, match="does not exist"):
        load_agent(f"ppo:{tmp_path / 'missing.zip'}")
    with pytest.raises(CheckpointError, match="no checkpoint"):
        load_agent(f"ppo:{tmp_path}")
    (tmp_path / "corrupt.zip").write_bytes(b"PK\x03\x04not really a zip")
    with pytest.raises(CheckpointError, match="corrupt.zip: not a readable checkpoint"):
        load_agent(f"ppo:{tmp_path / 'corrupt.zip'}")
    (tmp_path / "empty.zip").write_bytes(b"")
    with pytest.raises(CheckpointError, match="empty.zip: not a readable checkpoint"):
        load_agent(f"sac:{tmp_path / 'empty.zip'}")
    (tmp_path / "tuned.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(CheckpointError, match="unreadable"):
        load_agent(f"tuned:{tmp_path / 'tuned.json'}")
    (tmp_path / "other.json").write_text('{"kind": "model"}', encoding="utf-8")
    with pytest.raises(CheckpointError, match="not a static agent"):
        load_agent(f"tuned:{tmp_path / 'other.json'}")
    with pytest.raises(CheckpointError, match="unknown kind"):
        load_agent(f"dqn:{tmp_path / 'x.zip'}")


def test_resume_from_corrupt_checkpoint(tmp_path: Path) -> None:
    from washout_gym.train.learning.training import read_train_config, train

    run = tmp_path / "run"
    run.mkdir()
    (run / "last.zip").write_bytes(b"PK\x05\x06" + b"\x00" * 18)  # an empty zip archive
    cfg = read_train_config({
        "algo": "ppo", "total_timesteps": 32, "n_envs": 2, "output": str(run),
        "env": {"config": "env/spms.yaml", "overrides": TINY},
        "hyperparameters": {"n_steps": 16, "batch_size": 32}})
    with pytest.raises(CheckpointError, match="last.zip: not a Stable-Baselines3 checkpoint"):
        train(cfg, resume=True, progress=False)


def test_every_error_is_a_washout_gym_error() -> None:
    for cls in (ActionError, CheckpointError, ConfigError, ScenarioError):
        assert issubclass(cls, WashoutGymError) and issubclass(cls, ValueError)
