"""TorchRL: ``GymEnv`` on a registered id passes ``check_env_specs`` and rolls out (with the
env's info terms read into the tensordict). Needs the ``[torchrl]`` extra."""

from __future__ import annotations

import numpy as np
import pytest

torchrl = pytest.importorskip(
    "torchrl", reason="TorchRL is not installed: pip install -e '.[torchrl]'")

from torchrl.envs import GymEnv  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

ENV_ID = "washout_gym.envs:SPMSWashout-v0"
TINY = {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]}, "max_episode_steps": 6}


def test_gymenv_check_env_specs_and_rollout() -> None:
    env = GymEnv(ENV_ID, **TINY)
    env.set_seed(0)
    check_env_specs(env)
    td = env.rollout(14, break_when_any_done=False)
    assert td.batch_size == (14,)
    obs = td["next", "observation"].numpy()
    assert obs.shape == (14, 87) and obs.dtype == np.float32 and np.isfinite(obs).all()
    assert np.abs(obs).max() <= 10.0
    assert np.isfinite(td["next", "reward"].numpy()).all()
    # 6-step episodes end by truncation (the scenario's cap), never by termination
    assert int(td["next", "truncated"].sum()) == 2
    assert not td["next", "terminated"].any()
    env.close()


def test_info_terms_through_info_dict_reader() -> None:
    """The single env's info holds Python numbers (SB3's checker wants them); TorchRL's reader
    reads ``.dtype``, so the reader converts first (the recipe of docs/interop.md)."""
    from torchrl.envs.libs.gym import default_info_dict_reader

    class Reader(default_info_dict_reader):
        def __call__(self, info, tensordict):  # noqa: ANN001, ANN204
            return super().__call__({k: np.asarray(info[k], dtype=np.float32)
                                     for k in self.keys if k in info}, tensordict)

    env = GymEnv(ENV_ID, **TINY)
    env.set_info_dict_reader(Reader(
        ["guard_activations", "stroke_violations", "perceived_error_rms"]))
    env.set_seed(1)
    td = env.rollout(5)
    assert (td["next", "stroke_violations"] == 0).all()
    assert (td["next", "perceived_error_rms"] >= 0).all()
    env.close()


def test_seeded_rollouts_replay_exactly() -> None:
    import torch

    def run() -> torch.Tensor:
        env = GymEnv(ENV_ID, **TINY)
        env.set_seed(7)
        torch.manual_seed(0)
        td = env.rollout(6)
        env.close()
        return td["next", "observation"]

    assert torch.equal(run(), run())
