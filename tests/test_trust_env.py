"""Environment edges of issue 12: one reset-option parser for every env, and what
``gym.make(id, max_episode_steps=N)`` does (Gymnasium's TimeLimit) against the env's own
horizon (EnvHorizon, the native vector env)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from washout_gym.envs import EnvHorizon
from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.vector_env import WashoutTuningVectorEnv
from washout_gym.envs.washout_env import WashoutTuningEnv

ENV_ID = "washout_gym.envs:SPMSWashout-v0"
POOL = {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]}}
ZERO = np.zeros(15, np.float32)


@pytest.mark.parametrize("options, match", [
    (["x"], r"must be a mapping.*got list \['x'\]"),
    ("steps-surge-s0", "must be a mapping"),
    ({"scenari": "x"}, r"unknown reset option.*'scenari'.*allowed: \['scenario'\]"),
    ({"scenario": 3}, "must be a scenario name.*int 3"),
    ({"scenario": b"steps-surge-s0"}, "must be a scenario name"),
])
def test_bad_reset_options_everywhere(options: Any, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        WashoutTuningEnv(**POOL).reset(options=options)
    with pytest.raises(ScenarioError, match=match):
        WashoutTuningVectorEnv(2, **POOL).reset(options=options)
    venv = WashoutSB3VecEnv(2, **POOL)
    if isinstance(options, dict):
        venv.set_options(options)
        with pytest.raises(ScenarioError, match=match):
            venv.reset()


def test_vector_reset_option_lists() -> None:
    venv = WashoutTuningVectorEnv(2, **POOL)
    _, info = venv.reset(seed=0, options={"scenario": ["pulses-roll-s0", None]})
    assert info["scenario"][0] == "pulses-roll-s0"
    _, info = venv.reset(options={"scenario": np.array(["steps-surge-s0"] * 2)})
    assert list(info["scenario"]) == ["steps-surge-s0"] * 2
    with pytest.raises(ScenarioError, match="needs 2 names"):
        venv.reset(options={"scenario": ["steps-surge-s0"]})
    with pytest.raises(ScenarioError, match=r"'scenario'\[1\] must be a scenario name"):
        venv.reset(options={"scenario": ["steps-surge-s0", 5]})


@pytest.mark.parametrize("seed", ["x", 1.5, {"a": 1}, -1])
def test_bad_reset_seed_is_gymnasiums_error_in_the_vector_env_too(seed: Any) -> None:
    """A seed that is not a non-negative int is Gymnasium's own seed error in the native vector
    env, as in the single env (a str was a bare TypeError from ``seed + i``)."""
    with pytest.raises(gym.error.Error, match="Seed must be") as single:
        WashoutTuningEnv(**POOL).reset(seed=seed)
    with pytest.raises(gym.error.Error, match="Seed must be") as vector:
        WashoutTuningVectorEnv(2, **POOL).reset(seed=seed)
    assert str(vector.value) == str(single.value)


@pytest.mark.parametrize("seed", ["x", 1.5, {"a": 1}, -1, True, np.int64(3)])
def test_bad_seed_is_refused_by_the_sb3_vec_env_at_seed(seed: Any) -> None:
    """``WashoutSB3VecEnv.seed`` refuses a seed that is not None or a non-negative int (a bool
    neither) at once, with the native vector env's Gymnasium seed error (a str was a bare
    TypeError from ``seed + i``, -1 and 1.5 failed only at the next reset, True seeded 1);
    the seeds it had stay as they were."""
    venv = WashoutSB3VecEnv(2, **POOL)
    with pytest.raises(gym.error.Error, match="Seed must be") as sb3:
        venv.seed(seed)
    assert venv._seeds == [None, None]
    if not isinstance(seed, bool):
        with pytest.raises(gym.error.Error) as native:
            WashoutTuningVectorEnv(2, **POOL).reset(seed=seed)
        assert str(sb3.value) == str(native.value)
    else:
        assert "not a bool" in str(sb3.value)
    assert venv.seed(0) == [0, 1] and venv.seed(None)[1] == venv._seeds[0] + 1
    venv.reset()


@pytest.mark.parametrize("seed", [True, False])
def test_bool_seed_is_refused_alike_by_the_single_vector_and_sb3_envs(seed: bool) -> None:
    """A bool seed (an int to Python and to Gymnasium's check) is refused by the single env
    (through gym.make) and the native vector env's ``reset`` (as the seed or one of a list's)
    with the SB3 adapter's message; before, both resets seeded with it (True as 1)."""
    with pytest.raises(gym.error.Error) as sb3:
        WashoutSB3VecEnv(2, **POOL).seed(seed)
    assert "not a bool" in str(sb3.value)
    env = gym.make(ENV_ID, **POOL)
    venv = WashoutTuningVectorEnv(2, **POOL)
    for reset in (lambda: env.reset(seed=seed), lambda: venv.reset(seed=seed),
                  lambda: venv.reset(seed=[0, seed])):
        with pytest.raises(gym.error.Error) as got:
            reset()
        assert str(got.value) == str(sb3.value)
    assert env.reset(seed=1)[1]["scenario"] and venv.reset(seed=[0, 1])[1]["scenario"].size


def test_gym_make_max_episode_steps_is_gymnasiums_time_limit() -> None:
    """Documented behaviour: Gymnasium takes the keyword (TimeLimit, outside the env)."""
    env = gym.make(ENV_ID, max_episode_steps=3, **POOL)
    assert env.unwrapped.cfg.max_episode_steps == 0  # the env never saw it
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, info = env.step(ZERO)
    assert truncated and "episode_metrics" not in info
    env.step(ZERO)  # the env's own episode goes on


def test_env_horizon_hands_the_time_limit_to_the_env() -> None:
    env = EnvHorizon(gym.make(ENV_ID, max_episode_steps=3, **POOL))
    for _ in range(2):  # every episode, not only the first
        env.reset(seed=0)
        for k in range(3):
            _, _, terminated, truncated, info = env.step(ZERO)
            assert truncated == (k == 2) and not terminated
        assert info["episode_metrics"]["perceived_error_rms"] >= 0.0
        with pytest.raises(RuntimeError, match="call reset"):
            env.step(ZERO)
    assert env.unwrapped.cfg.max_episode_steps == 3
    # without a TimeLimit it changes nothing
    plain = EnvHorizon(gym.make(ENV_ID, **POOL))
    plain.reset(seed=0)
    assert plain.unwrapped.cfg.max_episode_steps == 0


def test_make_vec_max_episode_steps_is_the_vector_envs_own() -> None:
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                        max_episode_steps=3, **POOL)
    venv.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, _ = venv.step(np.zeros((2, 15), np.float32))
    assert trunc.all() and not term.any()
