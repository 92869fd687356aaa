"""The observation (envs/observation.py): one table drives the Box, the values and the env's
docstring; scales come from the configuration and the motion base."""

from __future__ import annotations

import re

import numpy as np

from washout_gym.envs import observation as O
from washout_gym.envs.washout_env import WashoutTuningEnv


def _docstring_rows() -> list[tuple[str, ...]]:
    doc = WashoutTuningEnv.__doc__ or ""
    section = doc.split("## Observation Space", 1)[1].split("## Rewards", 1)[0]
    rows = [line.strip() for line in section.splitlines() if line.strip().startswith("|")]
    cells = [tuple(c.strip() for c in r.strip("|").split("|")) for r in rows]
    return [c for c in cells[2:]]          # without the header and the rule


def test_the_docstring_table_is_the_observation_table() -> None:
    assert _docstring_rows() == O.table_rows()
    doc = WashoutTuningEnv.__doc__ or ""
    m = re.search(r"Box\(-(\d+), (\d+), \((\d+) \+ d,\), float32\)", doc)
    assert m is not None, "the docstring states the Box as Box(-B, B, (n + d,), float32)"
    assert float(m.group(1)) == float(m.group(2)) == O.OBS_BOUND
    assert int(m.group(3)) == O.fixed_size()


def test_the_box_and_the_blocks_agree() -> None:
    env = WashoutTuningEnv()
    d = env.batch.n_act
    assert env.observation_space.shape == (O.fixed_size() + d,)
    sl = env.batch.obs_map.slices
    assert sl["action"] == slice(36, 36 + d) and sl["cue_features"] == slice(42 + d, 72 + d)


def test_scales_come_from_the_base_and_the_config() -> None:
    spms = WashoutTuningEnv("env/spms.yaml")
    fsaa = WashoutTuningEnv("env/fsaa.yaml")
    g = spms.cfg.sim.spms.geometry
    for env, margin in ((spms, 0.5 * (g.leg_max - g.leg_min)), (fsaa, None)):
        m = env.batch.obs_map
        base = env.batch.core.base
        f = m.record["factor"][0]
        np.testing.assert_allclose(f[m.slices["pose"]], 1.0 / base.p_l)
        np.testing.assert_allclose(f[m.slices["velocity"]], 1.0 / base.v_l)
        want = 1.0 / (base.p_l if margin is None else np.full(6, margin))
        np.testing.assert_allclose(f[m.slices["margins"]], want)
        np.testing.assert_allclose(f[m.slices["aircraft_f"]], 1.0 / (0.5 * env.cfg.sim.g))
        np.testing.assert_allclose(f[m.slices["perceived_ac"]],
                                   1.0 / (10.0 * env.batch.core.thresholds))


def test_observe_is_fresh_clipped_float32_and_keeps_nan() -> None:
    env = WashoutTuningEnv()
    env.reset(seed=0)
    b = env.batch
    o1, o2 = b.observe(), b.observe()
    assert o1.dtype == np.float32 and o1 is not o2 and np.array_equal(o1, o2)
    sig = np.array(b.state["signals"])
    sig[0, O.signal_slices(b.n_act)["pose"].start] = 1e9
    sig[0, O.signal_slices(b.n_act)["velocity"].start] = np.nan
    o = b.obs_map.observe(sig)
    assert o[0, b.obs_map.slices["pose"].start] == O.OBS_BOUND
    assert np.isnan(o[0, b.obs_map.slices["velocity"].start])
