"""What the env offers context tuning (docs/physics.md §8.4): causal multi-timescale cue
features in the observation, the shadow-drive reward, the action bank, family sampling and
the observation's configurable blocks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from washout_gym.envs.action import BankActions
from washout_gym.envs.config.env import ActionBank
from washout_gym.envs.cue_features import FEATURE_NAMES, N_BANDS, N_FEATURES, features_of
from washout_gym.envs.observation import BLOCK_NAMES, FEATURE_SCALE
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.util.errors import ActionError, ConfigError
from washout_gym.envs.washout_env import WashoutTuningEnv

SCENARIO = "dryden-light-s0"
DT = 0.01
THR = np.array([0.17, 0.17, 0.28, 0.0035, 0.0035, 0.0026])


def _cues(env: WashoutTuningEnv, name: str) -> np.ndarray:
    """The scenario's aircraft cues (fx, fy, fz with upright 1 g removed, p, q, r)."""
    b = env.batch
    i = b.bank.index[name]
    o, n = int(b.bank.offsets[i]), int(b.bank.lengths[i])
    x = b.bank.data[o:o + n, :6].copy()
    x[:, 2] += env.cfg.sim.g
    return x


def test_the_env_shows_the_features_of_the_cues_flown_so_far() -> None:
    env = WashoutTuningEnv(scenarios={"names": [SCENARIO]})
    obs, _ = env.reset(seed=0)
    want = features_of(_cues(env, SCENARIO), env.cfg.sim.dt, env.batch.core.thresholds)
    np.testing.assert_allclose(env.batch.signal("cue_features")[0], want[0], atol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(7):
        obs, *_ = env.step(rng.uniform(-1, 1, 15).astype(np.float32))
        k = int(env.batch.k[0])                 # sim steps flown: samples 0 .. k-1 seen
        np.testing.assert_allclose(env.batch.signal("cue_features")[0], want[k - 1],
                                   rtol=1e-12, atol=1e-12)
        block = env.batch.obs_map.slices["cue_features"]
        np.testing.assert_array_equal(obs[block], (want[k - 1] / FEATURE_SCALE)
                                      .astype(np.float32))


def test_features_are_causal() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3000, 6)) * THR
    y = x.copy()
    y[1500:] *= -7.0                              # a different future
    fx, fy = features_of(x, DT, THR), features_of(y, DT, THR)
    np.testing.assert_array_equal(fx[:1500], fy[:1500])
    assert not np.allclose(fx[1500:], fy[1500:])


@pytest.mark.parametrize(("omega", "band"), [(12.0, 0), (1.0, 1), (0.2, 2), (0.04, 3)])
def test_a_sine_lights_its_own_band(omega: float, band: int) -> None:
    """A surge sinusoid of frequency omega [rad/s] at 10 thresholds: after 5 minutes its band
    reads highest of the four, and the other channels read 0."""
    t = np.arange(0.0, 300.0, DT)
    x = np.zeros((t.size, 6))
    x[:, 0] = 10 * THR[0] * np.sin(omega * t)
    f = features_of(x, DT, THR)[-1].reshape(6, N_BANDS + 1)
    assert int(np.argmax(f[0, :N_BANDS])) == band, f[0]
    assert np.abs(f[1:]).max() == 0.0


def test_a_sustained_force_reads_as_sustained_not_as_a_band() -> None:
    x = np.zeros((6000, 6))
    x[:, 0] = 2.0                                 # 2 m/s² surge all along
    f = features_of(x, DT, THR)[-1]
    i = FEATURE_NAMES.index("fx_sustained")
    assert f[i] == pytest.approx(np.arcsinh(2.0 / THR[0]))
    assert np.abs(np.delete(f, i)).max() == 0.0   # trimmed flight: no band energy


def _shadow_env(mode: str, **kw: object) -> WashoutTuningEnv:
    return WashoutTuningEnv(scenarios={"names": [SCENARIO]},
                            reward={"mode": mode, "action_change": 0.0}, **kw)


@pytest.mark.parametrize("mode", ["shadow_log_ratio", "shadow_relative"])
def test_the_reference_drive_earns_zero_against_its_own_shadow(mode: str) -> None:
    env = _shadow_env(mode)
    env.reset(seed=0)
    for _ in range(30):
        _, _, _, _, info = env.step(np.zeros(15, np.float32))
        assert abs(info["reward_perceived_error"]) < 1e-9


def test_the_log_ratio_is_that_of_the_two_drives_errors() -> None:
    """Per interval, the shadow_log_ratio term is -0.5 log((MS + eps) / (MS_ref + eps)), with
    MS the agent's weighted mean squared error (the error mode's term, same actions) and
    MS_ref the reference drive's on the same scenario."""
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (40, 15)).astype(np.float32)
    envs = {m: _shadow_env(m) for m in ("shadow_log_ratio", "error")}
    ref = _shadow_env("error")
    for e in (*envs.values(), ref):
        e.reset(seed=0)
    for a in actions:
        got = envs["shadow_log_ratio"].step(a)[4]["reward_perceived_error"]
        ms = -envs["error"].step(a)[4]["reward_perceived_error"]
        ms_ref = -ref.step(np.zeros(15, np.float32))[4]["reward_perceived_error"]
        assert got == pytest.approx(-0.5 * np.log((ms + 0.01) / (ms_ref + 0.01)), rel=1e-9,
                                    abs=1e-12)


def test_shadow_relative_sums_to_the_episode_change() -> None:
    """In the static variant one interval is the whole scenario: the term is exactly
    -(MS / MS_shadow - 1) with eps, and -log-ratio for shadow_log_ratio."""
    out = {}
    for mode in ("shadow_log_ratio", "shadow_relative", "error"):
        env = WashoutTuningEnv("env/spms_static.yaml", scenarios={"names": [SCENARIO]},
                               reward={"mode": mode, "action_change": 0.0, "epsilon": 0.01})
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.full(15, 0.4, np.float32))
        out[mode] = info["reward_perceived_error"]
    ref = WashoutTuningEnv("env/spms_static.yaml", scenarios={"names": [SCENARIO]},
                           reward={"action_change": 0.0})
    ref.reset(seed=0)
    ms_ref = -ref.step(np.zeros(15, np.float32))[4]["reward_perceived_error"]
    ms = -out["error"]
    assert out["shadow_log_ratio"] == pytest.approx(-0.5 * np.log((ms + 0.01) / (ms_ref + 0.01)),
                                                    rel=1e-9)
    assert out["shadow_relative"] == pytest.approx(-(ms - ms_ref) / (ms_ref + 0.01), rel=1e-9)


def _bank_file(tmp_path: Path, vectors: list[list[float]], names: list[str] | None = None,
               kind: str = "bank") -> Path:
    env = WashoutTuningEnv()
    names = list(env.batch.actions.names) if names is None else names
    p = tmp_path / "bank.json"
    p.write_text(json.dumps({"kind": kind, "action_names": names, "vectors": [
        {"label": f"v{i}", "action": v} for i, v in enumerate(vectors)]}))
    return p


def test_a_bank_action_chooses_or_blends_the_vectors(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    vecs = rng.uniform(-1, 1, (3, 15)).round(3).tolist()
    env = WashoutTuningEnv(action_bank={"file": str(_bank_file(tmp_path, vecs)),
                                        "temperature": 50.0})
    assert env.action_space.shape == (3,)
    env.reset(seed=0)
    env.step(np.array([-1.0, 1.0, -1.0], np.float32))
    np.testing.assert_allclose(env.batch.action[0], vecs[1], atol=1e-12)
    env.step(np.zeros(3, np.float32))                       # equal weights: the mean
    np.testing.assert_allclose(env.batch.action[0], np.mean(vecs, axis=0), atol=1e-12)


def test_bank_weights_are_a_softmax() -> None:
    bank = ActionBank(((0.0,) * 15, (0.5,) * 15), ("a", "b"), 4.0, "<test>")
    ba = BankActions(bank, WashoutTuningEnv().batch.actions)
    w = ba.weights(np.array([[1.0, -1.0], [0.0, 0.0]]))
    np.testing.assert_allclose(w, [[1 / (1 + np.exp(-8)), 1 - 1 / (1 + np.exp(-8))],
                                   [0.5, 0.5]])


def test_bank_files_that_do_not_fit_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not a bank file"):
        WashoutTuningEnv(action_bank={"file": str(_bank_file(tmp_path, [[0.0] * 15],
                                                             kind="tuned"))})
    with pytest.raises(ConfigError, match="the env exposes"):
        WashoutTuningEnv(action_bank={"file": str(_bank_file(tmp_path, [[0.0] * 3],
                                                             names=["a", "b", "c"]))})
    with pytest.raises(ConfigError, match=r"finite entries in \[-1, 1\]"):
        WashoutTuningEnv(action_bank={"file": str(_bank_file(tmp_path, [[2.0] * 15]))})
    v = WashoutTuningEnv(action_bank={"file": str(_bank_file(tmp_path, [[0.0] * 15]))})
    with pytest.raises(ActionError, match="one weight per bank vector"):
        v.reset(seed=0)
        v.step(np.zeros(15, np.float32))


def test_family_sampling_weighs_every_family_the_same() -> None:
    env = WashoutTuningEnv(scenarios={"sampling": "family"})
    lib = ScenarioLibrary.from_config(env.cfg.scenario_config)
    rng = np.random.default_rng(0)
    fams = [lib.entry(env.batch.draw_scenario(rng)).family for _ in range(20000)]
    names, counts = np.unique(fams, return_counts=True)
    pool_fams = {lib.entry(n).family for n in env.batch.pool}
    assert set(names) == pool_fams
    share = counts / counts.sum()
    assert share.min() > 0.8 / len(names) and share.max() < 1.2 / len(names)


def test_observation_blocks_are_chosen_by_config() -> None:
    env = WashoutTuningEnv(observation={"blocks": ["aircraft_f", "cue_features"]})
    assert env.observation_space.shape == (3 + N_FEATURES,)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3 + N_FEATURES,)
    with pytest.raises(ConfigError, match="block names from"):
        WashoutTuningEnv(observation={"blocks": ["progress"]})
    assert "progress" not in BLOCK_NAMES       # it leaked the scenario's length


def test_a_default_vector_is_what_zero_stands_for(tmp_path: Path) -> None:
    vecs = [[0.0] * 15, [0.5] * 15, [-0.5] * 15]
    p = _bank_file(tmp_path, vecs)
    env = WashoutTuningEnv(action_bank={"file": str(p), "temperature": 8.0, "default": "v2"})
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    np.testing.assert_allclose(env.batch.action[0], vecs[2], atol=2e-3)
    env.step(np.array([-1.0, 1.0, -1.0], np.float32))      # another vector takes over
    np.testing.assert_allclose(env.batch.action[0], vecs[1], atol=1e-3)
    with pytest.raises(ConfigError, match="the bank's labels"):
        WashoutTuningEnv(action_bank={"file": str(p), "default": "nope"})


def test_features_are_computed_only_when_shown() -> None:
    """Without the block the physics is unchanged (same rewards, same other observation
    entries) and the features are not computed."""
    a = WashoutTuningEnv(scenarios={"names": [SCENARIO]})
    b = WashoutTuningEnv(scenarios={"names": [SCENARIO]}, observation={"blocks": [
        n for n in BLOCK_NAMES if n != "cue_features"]})
    oa, _ = a.reset(seed=0)
    ob, _ = b.reset(seed=0)
    rng = np.random.default_rng(4)
    for _ in range(5):
        act = rng.uniform(-1, 1, 15).astype(np.float32)
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        assert ra == rb
        np.testing.assert_array_equal(oa[:ob.size], ob)
    assert b.batch.feature_table.shape[0] == 0          # nothing tabulated
    assert a.batch.feature_table.shape[0] > 0
    assert np.abs(oa[a.batch.obs_map.slices["cue_features"]]).max() > 0.0


def _live_features(b, members: np.ndarray) -> np.ndarray:
    """The members' features from their cues stepped one sim step at a time, as the env did
    before the table (features_reset_1, then features_step_1 on every row flown, holding the
    last sample past the end), by the package's own compiled kernels."""
    import numba

    from washout_gym.envs.cue_features import (
        CUE_FEATURES,
        features_out_1,
        features_reset_1,
        features_step_1,
    )

    @numba.njit
    def live(fm, st, bank, start, length, k, g, out):  # type: ignore[no-untyped-def]
        s = st[0]
        features_reset_1(s, bank, start, g)
        for r in range(k):
            features_step_1(fm[0], s, bank, start + min(r, length - 1), g)
        features_out_1(fm[0], s, out, 0)

    out = np.zeros((members.size, N_FEATURES))
    for j, i in enumerate(members):
        st = np.zeros(1, dtype=CUE_FEATURES)
        start, length, k = (int(b.state[f][i]) for f in ("start", "length", "k"))
        live(b.model["features"], st, b.bank.data, start, length, k, b.cfg.sim.g, out[j])
    return out


def test_the_tabulated_features_are_those_stepped_live_bit_for_bit() -> None:
    """The table (cue_features.tabulate_into) gives the observation exactly the features
    the chain stepped with the episode gave, within the scenario and past its end (a member
    stepped on after its episode holds the last sample), through a pickle too."""
    import pickle

    from washout_gym.envs.episodes import EpisodeBatch

    cfg = WashoutTuningEnv(scenarios={"names": [SCENARIO, "dryden-light-s1"]}).cfg
    b = EpisodeBatch(cfg, 2)
    b.reset_members(np.arange(2), [SCENARIO, "dryden-light-s1"])
    members = np.arange(2)
    np.testing.assert_array_equal(b.signal("cue_features"), _live_features(b, members))
    rng = np.random.default_rng(5)
    horizon = int(b.horizon.max())
    checked = {"inside": 0, "past": 0}
    for t in range(horizon + 4):
        if t == horizon // 2:
            b = pickle.loads(pickle.dumps(b))     # the table is rebuilt, not pickled
        b.step(b.validate_actions(rng.uniform(-1, 1, (2, b.n_act)).astype(np.float32)))
        if t % 37 == 0 or t >= horizon - 2:
            np.testing.assert_array_equal(b.signal("cue_features"),
                                          _live_features(b, members))
            checked["past" if (b.k > b.state["length"]).any() else "inside"] += 1
    assert checked["inside"] > 3 and checked["past"] >= 3


def test_a_scenario_added_later_gets_its_table() -> None:
    """A scenario is tabulated when a member first flies it; a reset onto a scenario the bank
    did not hold extends the table, and the rows of the scenarios already there stay."""
    from washout_gym.envs.episodes import EpisodeBatch

    cfg = WashoutTuningEnv(scenarios={"names": [SCENARIO]}).cfg
    b = EpisodeBatch(cfg, 1)
    assert not b.feature_table.any()                    # nothing flown, nothing tabulated
    b.reset_members(np.arange(1), [SCENARIO])
    before = b.feature_table.copy()
    assert before.any()
    b.reset_members(np.arange(1), ["dryden-light-s1"])
    assert b.feature_table.shape[0] > before.shape[0]
    i = b.bank.index[SCENARIO]
    r = int(b.feature_rows[i])
    np.testing.assert_array_equal(b.feature_table[r:r + before.shape[0]], before)
    for _ in range(3):
        b.step(b.validate_actions(np.zeros((1, b.n_act), dtype=np.float32)))
    np.testing.assert_array_equal(b.signal("cue_features"), _live_features(b, np.arange(1)))


def test_a_bank_grown_by_someone_else_is_caught_up_at_the_next_reset() -> None:
    """Code that ensures scenarios on a batch's bank directly (as the context fit does) leaves
    the batch's feature table and shadow rows to be extended at its next reset."""
    from washout_gym.envs.episodes import EpisodeBatch

    cfg = WashoutTuningEnv(scenarios={"names": [SCENARIO]}).cfg
    b = EpisodeBatch(cfg, 1)
    b.bank.ensure(["dryden-light-s1"])
    b.reset_members(np.arange(1), ["dryden-light-s1"])
    assert b.shadow.shape[0] == b.bank.data.shape[0]
    for _ in range(3):
        b.step(b.validate_actions(np.zeros((1, b.n_act), dtype=np.float32)))
    np.testing.assert_array_equal(b.signal("cue_features"), _live_features(b, np.arange(1)))
