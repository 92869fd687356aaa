"""The scenario bank (envs/scenarios/bank.py): an env holds only the scenarios its pool can
draw; large banks are memory-mapped from the cache and shared; recordings the pool does not
draw are never read."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.scenarios.bank import ScenarioBank
from washout_gym.envs.scenarios.record import Scenario
from washout_gym.envs.util.errors import ScenarioError


def _config(tmp: Path) -> Path:
    """Two good recordings (one NPZ, one CSV) and a broken one, all named in the config."""
    t = np.arange(300) * 0.01
    f = np.zeros((300, 3))
    f[:, 2] = -9.80665
    f[100:, 0] = 1.0
    for i, name in enumerate(("rec-a", "rec-b")):
        sc = Scenario(name, "mine", "file", t, f * (i + 1), np.zeros((300, 3)))
        (sc.to_npz if i == 0 else sc.to_csv)(tmp / (f"{name}.npz" if i == 0 else f"{name}.csv"))
    (tmp / "broken.csv").write_text("t_s,fx_m_s2\n0.0,not-a-number\n", encoding="utf-8")
    lines = ["name: bank-test", "description: bank test", "library_seed: 0",
             "synthetic_dt_s: 0.01", "recordings:", "  min_duration_s: 1.0", "  files:",
             "    - {path: rec-a.npz, name: rec-a, family: mine, split: train}",
             "    - {path: rec-b.csv, name: rec-b, split: train}",
             "    - {path: broken.csv, name: broken, split: train}",
             "aircraft: {}", "families: {}"]
    path = tmp / "scenarios.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_a_pool_reads_only_its_scenarios(tmp_path: Path) -> None:
    cfg = _config(tmp_path)
    lib = ScenarioLibrary.from_config(cfg, tmp_path / "cache")   # the broken file is not read
    assert {"rec-a", "rec-b", "broken"} <= set(lib.names())
    fams = lib.families()      # family from the config, else from the CSV's header lines
    assert fams["mine"].names == ("rec-a", "rec-b") and fams["recordings"].names == ("broken",)
    bank = ScenarioBank(str(cfg), 0.01, cache_dir=tmp_path / "cache")
    bank.ensure(["rec-b"])
    assert bank.names == ["rec-b"] and bank.data.shape == (300, 6) and bank.mapped is None
    assert not bank.data.flags.writeable
    with pytest.raises(ScenarioError, match="not a number"):
        bank.ensure(["broken"])                                  # read when drawn
    with pytest.raises(ScenarioError, match="unknown scenario"):
        bank.ensure(["nope"])


def test_large_banks_are_memory_mapped_shared_and_pickle_as_their_file(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = _config(tmp_path)
    cache = tmp_path / "cache"
    small = ScenarioBank(str(cfg), 0.01, cache_dir=cache)
    small.ensure(["rec-a", "rec-b"])
    big = ScenarioBank(str(cfg), 0.01, map_above=100, cache_dir=cache)
    big.ensure(["rec-a", "rec-b"])
    assert big.mapped is not None and big.mapped.parent == cache / "banks"
    assert isinstance(big.data, np.memmap) and not big.data.flags.writeable
    np.testing.assert_array_equal(big.data, small.data)
    np.testing.assert_array_equal(big.offsets, small.offsets)
    # a second env on the pool finds the bank without reading the recording files again
    import washout_gym.envs.scenarios.library as library

    def no_reading(*args: object, **kw: object) -> None:
        raise AssertionError("a recording was read although its bank is cached")

    monkeypatch.setattr(library, "read_recording", no_reading)
    other = ScenarioBank(str(cfg), 0.01, map_above=100, cache_dir=cache)
    other.ensure(["rec-a", "rec-b"])
    assert other.mapped == big.mapped
    np.testing.assert_array_equal(other.data, small.data)
    monkeypatch.undo()
    clone = pickle.loads(pickle.dumps(big))
    assert clone.mapped == big.mapped and isinstance(clone.data, np.memmap)
    np.testing.assert_array_equal(clone.data, big.data)


def test_an_env_flies_a_mapped_bank_as_an_in_memory_one(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    import washout_gym.envs.scenarios.bank as bank_mod
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    cfg = _config(tmp_path)
    monkeypatch.setenv("WASHOUT_GYM_CACHE", str(tmp_path / "cache"))
    runs = []
    for above in (bank_mod.MAP_ABOVE_ROWS, 100):
        monkeypatch.setattr(bank_mod, "MAP_ABOVE_ROWS", above)
        env = WashoutTuningVectorEnv(2, scenarios={"config": str(cfg),
                                                   "names": ["rec-a", "rec-b"]})
        assert (env.batch.bank.mapped is not None) == (above == 100)
        obs, _ = env.reset(seed=0)
        out = [obs]
        for _ in range(5):
            out.append(env.step(np.full((2, 15), 0.3, np.float32))[0])
        runs.append(out)
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)
