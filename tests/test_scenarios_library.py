"""Library: registry, config-declared splits and their enforcement, cache behaviour."""

from __future__ import annotations

import warnings

import pytest
import yaml

from washout_gym.envs.config import config_root
from washout_gym.envs.errors import ConfigError, ScenarioError
from washout_gym.envs.scenarios import ScenarioLibrary, default_library
from washout_gym.envs.scenarios.cache import CacheWarning


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> ScenarioLibrary:
    return ScenarioLibrary.from_config(cache_dir=tmp_path_factory.getbasetemp() / "sc-cache")


def test_names_sorted_and_partitioned(lib: ScenarioLibrary) -> None:
    all_ = lib.names("all")
    tr, va, ho = lib.names("train"), lib.names("validation"), lib.names("heldout")
    assert all_ == sorted(all_) and tr == sorted(tr)
    assert set(tr) | set(va) | set(ho) == set(all_)
    assert not (set(tr) & set(va)) and not (set(tr) & set(ho)) and not (set(va) & set(ho))
    assert 40 <= len(all_) <= 160 and len(va) > 0
    for n in va:
        assert lib.families()[lib.entry(n).family].split == "train"


def test_heldout_families_and_seeds_as_configured(lib: ScenarioLibrary) -> None:
    data = yaml.safe_load((config_root() / "scenarios.yaml").read_text())
    fams = data["families"]
    held_fams = {f for f, v in fams.items() if v["split"] == "heldout"}
    assert {"omct", "multisine", "transport_engine_failure", "fighter"} <= held_fams
    train_ish = set(lib.names("train")) | set(lib.names("validation"))
    for f in held_fams:
        names = lib.families()[f].names
        assert names and all(lib.split_of(n) == "heldout" for n in names)
        assert not (set(names) & train_ish)
    # train families: every configured held-out seed is held out, and is never trained on
    for f, v in fams.items():
        if v["split"] != "train":
            continue
        for split in ("train", "validation", "heldout"):
            for s in v["seeds"].get(split, []):
                hits = [n for n in lib.families()[f].names if n.endswith(f"-s{s}")]
                assert hits and all(lib.split_of(n) == split for n in hits)
    # families never straddle: a family is either wholly held out or has training names
    for fam in lib.families().values():
        splits = {lib.split_of(n) for n in fam.names}
        assert fam.split == "heldout" and splits == {"heldout"} or "train" in splits or \
            fam.source == "file"


def test_unknown_name_lists_close_matches(lib: ScenarioLibrary) -> None:
    with pytest.raises(ScenarioError, match="steps-roll-s0.*scenarios list"):
        lib.get("steps-rol-s0")
    with pytest.raises(ScenarioError):
        lib.names("test")


def test_get_memoised(lib: ScenarioLibrary) -> None:
    assert lib.get("steps-yaw-s0") is lib.get("steps-yaw-s0")


def test_example_recording_in_library(lib: ScenarioLibrary) -> None:
    sc = lib.get("recording-example")
    assert sc.source == "file" and lib.split_of("recording-example") == "heldout"
    assert 200 <= sc.n <= 1000


def test_add_file(lib: ScenarioLibrary, tmp_path) -> None:
    sc = lib.get("sines-roll-s0")
    p = sc.replace(name="my-rec").to_csv(tmp_path / "mine.csv")
    other = ScenarioLibrary.from_config(cache_dir=tmp_path / "c")
    name = other.add_file(p, split="train")
    assert name == "my-rec" and name in other.names("train")
    assert other.get(name).identical(sc.replace(name="my-rec", family="recordings"))
    with pytest.raises(ScenarioError, match="already exists"):
        other.add_file(p)


def test_cache_corruption_regenerated(tmp_path) -> None:
    a = ScenarioLibrary.from_config(cache_dir=tmp_path)
    name = "fighter-turn-s0"
    sc = a.get(name)
    assert a.cache.misses == 1
    files = list((tmp_path / "scenarios").glob("fighter-turn-s0-*.npz"))
    assert len(files) == 1 and not list((tmp_path / "scenarios").glob(".*.tmp-*"))
    b = ScenarioLibrary.from_config(cache_dir=tmp_path)
    assert b.get(name).identical(sc) and b.cache.hits == 1
    raw = bytearray(files[0].read_bytes())
    files[0].write_bytes(bytes(raw[: len(raw) // 3]))  # truncated entry
    c = ScenarioLibrary.from_config(cache_dir=tmp_path)
    with pytest.warns(CacheWarning, match="damaged"):
        again = c.get(name)
    assert again.identical(sc) and c.cache.misses == 1
    d = ScenarioLibrary.from_config(cache_dir=tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert d.get(name).identical(sc)


def test_cache_env_var(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("WASHOUT_GYM_CACHE", str(tmp_path / "env-cache"))
    lib = ScenarioLibrary.from_config()
    assert lib.cache.root == tmp_path / "env-cache"


def test_default_library_memoised(monkeypatch, tmp_path) -> None:
    import washout_gym.envs.scenarios.library as L

    monkeypatch.setattr(L, "_DEFAULT", None)
    monkeypatch.setenv("WASHOUT_GYM_CACHE", str(tmp_path))
    assert default_library() is default_library()


def _write(tmp_path, mutate) -> str:
    data = yaml.safe_load((config_root() / "scenarios.yaml").read_text())
    data["recordings"]["files"] = []
    mutate(data)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d["families"]["steps"].update(colour="red"), "families.steps.colour"),
    (lambda d: d["families"]["steps"]["params"].update(amplitude_g=[0.3, 0.1]), "amplitude_g"),
    (lambda d: d["families"]["steps"]["seeds"].update(heldout=[0]), "disjoint"),
    (lambda d: d["families"]["sines"].update(split="test"), "split"),
    (lambda d: d["families"]["transport_turn"]["manoeuvres"].update(barrel_roll={}),
     "barrel_roll"),
    (lambda d: d["families"]["transport_turn"]["manoeuvres"]["turn"].pop("bank_deg"),
     "bank_deg"),
    (lambda d: d["aircraft"]["transport"].update(model="737"), "sockets"),
])
def test_config_errors_name_the_key(tmp_path, mutate, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        ScenarioLibrary.from_config(_write(tmp_path, mutate), cache_dir=tmp_path)
