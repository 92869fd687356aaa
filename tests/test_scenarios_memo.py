"""The process-wide scenario memo (envs/scenarios/memo.py): a second env construction reads no
synthetic scenario or JSBSim flight again and gets the same bank bit for bit; an entry changed
on disk, a recording file, tighter reading limits and an edited config take the reading path
again; the memo's bound holds."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from washout_gym.envs.scenarios import ScenarioLibrary, memo
from washout_gym.envs.scenarios.bank import ScenarioBank
from washout_gym.envs.scenarios.record import Scenario
from washout_gym.envs.util.errors import ConfigError, ScenarioError
from washout_gym.envs.util.lru import BoundedLRU
from washout_gym.envs.util.reading import parse_yaml, read_limits


@pytest.fixture()
def fresh_memo() -> None:
    memo.SAMPLES.clear()


def _pool(lib: ScenarioLibrary) -> tuple[list[str], list[str]]:
    """Some synthetic scenarios and some JSBSim flights of the packaged library."""
    synthetic = [n for n in lib.names("train") if lib.entry(n).source == "synthetic"][:6]
    flights = [n for n in lib.names("train") if lib.entry(n).source == "jsbsim"][:3]
    assert synthetic and flights
    return synthetic, flights


def test_a_second_bank_reads_nothing_again_and_is_the_same_bit_for_bit(
        fresh_memo: None, monkeypatch: pytest.MonkeyPatch) -> None:
    lib = ScenarioLibrary.from_config()
    synthetic, flights = _pool(lib)
    names = [*synthetic, *flights]
    first = ScenarioBank("pkg:scenarios.yaml", 0.01)
    first.ensure(names)                  # flies the flights if the cache does not hold them
    assert len(memo.SAMPLES) == len(names)
    from washout_gym.envs.scenarios import library as library_mod

    def built(self: ScenarioLibrary, name: str) -> Scenario:
        raise AssertionError(f"{name} was built or read again")

    monkeypatch.setattr(library_mod.ScenarioLibrary, "get", built)
    hits = memo.SAMPLES.hits
    second = ScenarioBank("pkg:scenarios.yaml", 0.01)
    second.ensure(names)
    assert memo.SAMPLES.hits - hits == len(names)
    monkeypatch.undo()
    monkeypatch.setenv(memo.MEMO_ENV, "0")              # off: everything built and read anew
    memo.SAMPLES.clear()
    cold = ScenarioBank("pkg:scenarios.yaml", 0.01)
    cold.ensure(names)
    assert len(memo.SAMPLES) == 0
    for b in (first, second):
        assert b.names == cold.names
        np.testing.assert_array_equal(b.lengths, cold.lengths)
        assert b.data.tobytes() == cold.data.tobytes()
        assert not b.data.flags.writeable
    # another sim step is another entry, resampled from the scenario as without the memo
    monkeypatch.delenv(memo.MEMO_ENV)
    other = ScenarioBank("pkg:scenarios.yaml", 0.02)
    other.ensure(synthetic[:1])
    sc = lib.get(synthetic[0]).resample(0.02)
    assert other.data.tobytes() == np.concatenate([sc.specific_force, sc.angular_rate],
                                                  axis=1).tobytes()


def test_tighter_reading_limits_take_the_checked_path_again(fresh_memo: None) -> None:
    lib = ScenarioLibrary.from_config()
    name = _pool(lib)[0][0]
    ScenarioBank("pkg:scenarios.yaml", 0.005).ensure([name])      # memoised at 0.005 s
    n = len(lib.get(name).resample(0.005).t)
    with read_limits(samples=n - 1):       # resampling checks the count: refused as before
        with pytest.raises(ScenarioError, match="samples"):
            ScenarioBank("pkg:scenarios.yaml", 0.005).ensure([name])


def test_a_flight_entry_written_again_is_read_again(fresh_memo: None, tmp_path: Path) -> None:
    lib = ScenarioLibrary.from_config(cache_dir=tmp_path)
    name = _pool(lib)[1][0]
    assert lib.memo_key(name) is None                  # not flown yet: nothing to key on
    lib.get(name)
    key = lib.memo_key(name)
    assert key is not None and key == ScenarioLibrary.from_config(
        cache_dir=tmp_path).memo_key(name)
    entry = next((tmp_path / "scenarios").glob(f"{name}-*.npz"))
    st = entry.stat()
    os.utime(entry, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert lib.memo_key(name) != key


def test_a_recording_file_is_never_memoised(fresh_memo: None, tmp_path: Path) -> None:
    t = np.arange(300) * 0.01
    f = np.zeros((300, 3))
    f[:, 2] = -9.80665
    path = tmp_path / "rec.npz"
    Scenario("rec", "mine", "file", t, f, np.zeros((300, 3))).to_npz(path)
    (tmp_path / "scenarios.yaml").write_text(
        "name: memo-test\nlibrary_seed: 0\nsynthetic_dt_s: 0.01\nrecordings:\n"
        "  min_duration_s: 1.0\n  files:\n"
        "    - {path: rec.npz, name: rec, family: mine, split: train}\n"
        "aircraft: {}\nfamilies: {}\n", encoding="utf-8")
    cfg = str(tmp_path / "scenarios.yaml")
    a = ScenarioBank(cfg, 0.01, cache_dir=tmp_path / "cache")
    a.ensure(["rec"])
    assert ScenarioLibrary.from_config(cfg).memo_key("rec") is None
    f[:, 0] = 1.0                                       # the file edited: the next bank has it
    Scenario("rec", "mine", "file", t, f, np.zeros((300, 3))).to_npz(path)
    b = ScenarioBank(cfg, 0.01, cache_dir=tmp_path / "cache")
    b.ensure(["rec"])
    assert a.data[:, 0].max() == 0.0 and b.data[:, 0].min() == 1.0
    assert len(memo.SAMPLES) == 0


def test_the_memo_keeps_its_bound_least_recently_used_first(
        monkeypatch: pytest.MonkeyPatch) -> None:
    m = BoundedLRU(memo._bound)                         # as memo.SAMPLES
    monkeypatch.setenv(memo.MEMO_ENV, str(300 / 2**20))          # 300 bytes
    for k in "abc":
        m.put(k, k.upper(), 100)
    assert m.get("a") == "A"                            # a is now the most recently used
    m.put("d", "D", 100)                                # drops b, the least recently used
    assert m.get("b") is None and m.get("c") == "C" and m.get("a") == "A" and m.size == 300
    m.put("big", "X", 301)                              # larger than the bound: not stored
    assert m.get("big") is None and len(m) == 3
    m.put("a", "A2", 50)                                # replaced, its size counted once
    assert m.get("a") == "A2" and m.size == 250
    monkeypatch.setenv(memo.MEMO_ENV, "0")
    m.put("e", "E", 1)
    assert m.get("e") is None
    for bad in ("-1", "lots", "nan", "inf"):
        monkeypatch.setenv(memo.MEMO_ENV, bad)
        with pytest.raises(ValueError, match="WASHOUT_GYM_MEMO_MB.*finite number of MiB >= 0"):
            m.put("f", "F", 1)


def test_a_parsed_config_is_a_copy_and_an_edited_text_is_parsed_again() -> None:
    text = f"a: [1, 2]\nb: {{c: 3}}\nstamp: {time.time_ns()}\n"
    for where in ("one.yaml", "two.yaml", "three.yaml"):    # the first parses, the others hit
        got = parse_yaml(text, where, ConfigError)
        assert got["a"] == [1, 2] and got["b"] == {"c": 3}
        got["a"].append(99)
        got["b"]["c"] = -1
    assert parse_yaml(text.replace("c: 3", "c: 4"), "three.yaml", ConfigError)["b"] == {"c": 4}
    with pytest.raises(ConfigError, match="duplicate key"):
        parse_yaml(text + "a: 1\n", "dup.yaml", ConfigError)
