"""Library: registry, config-declared splits and their enforcement, cache behaviour."""

from __future__ import annotations

import warnings

import pytest
import yaml

from washout_gym.envs.config import config_root
from washout_gym.envs.scenarios import ScenarioLibrary, default_library
from washout_gym.envs.scenarios.cache import CacheWarning
from washout_gym.envs.util.errors import ConfigError, ScenarioError


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> ScenarioLibrary:
    return ScenarioLibrary.from_config(cache_dir=tmp_path_factory.getbasetemp() / "sc-cache")


def test_names_sorted_and_partitioned(lib: ScenarioLibrary) -> None:
    all_ = lib.names("all")
    tr, va, ho = lib.names("train"), lib.names("validation"), lib.names("heldout")
    assert all_ == sorted(all_) and tr == sorted(tr)
    assert set(tr) | set(va) | set(ho) == set(all_)
    assert not (set(tr) & set(va)) and not (set(tr) & set(ho)) and not (set(va) & set(ho))
    assert 40 <= len(all_) <= 500 and len(va) > 0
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


def test_heldout_never_in_train_or_validation(lib: ScenarioLibrary) -> None:
    """Disjoint by construction: no held-out family, held-out aircraft type (JSBSim model) or
    held-out (family, seed) appears in the train or validation split."""
    seen = set(lib.names("train")) | set(lib.names("validation"))
    held = lib.names("heldout")
    fams = lib.families()
    held_fams = {f for f, v in fams.items() if v.split == "heldout"}
    assert not {lib.entry(n).family for n in seen} & held_fams
    held_models = {ac.model for ac in lib.aircraft.values() if ac.heldout}
    seen_models = {lib.aircraft[lib.entry(n).generator].model for n in seen
                   if lib.entry(n).source == "jsbsim"}
    assert not held_models & seen_models
    # at least two held-out types besides today's fighter, one of them a transport, each
    # flown through several manoeuvres in its own held-out families
    new_types = [ac for ac in lib.aircraft.values() if ac.heldout and ac.model != "f16"]
    assert len(new_types) >= 2 and "transport" in {ac.aircraft_class for ac in new_types}
    assert {ac.aircraft_class for ac in new_types} - {"transport"}
    for ac in new_types:
        theirs = [n for n in held if lib.entry(n).source == "jsbsim"
                  and lib.entry(n).generator == ac.key]
        assert len({lib.entry(n).variant for n in theirs}) >= 3, ac.model
        assert {fams[lib.entry(n).family].split for n in theirs} == {"heldout"}
    # (family, seed, variant) of a held-out scenario never trains
    key = {(lib.entry(n).family, lib.entry(n).seed, lib.entry(n).variant) for n in held}
    assert not key & {(lib.entry(n).family, lib.entry(n).seed, lib.entry(n).variant)
                      for n in seen}
    # today's held-out families and seeds stay held out
    for n in ("steps-roll-s1", "dryden-light-s3", "dryden-moderate-s3", "transport_turn-s3",
              "light_aircraft-turn-s1", "multisine-lateral-s0", "omct-roll-k-5",
              "fighter-turn-s0", "transport_engine_failure-s0", "recording-example"):
        assert lib.split_of(n) == "heldout", n


def test_training_covers_the_judged_range(lib: ScenarioLibrary) -> None:
    """Sines and multisines over 0.1-16 rad/s on every channel, turbulence at three intensities
    and several JSBSim types, all in training families."""
    from washout_gym.envs.scenarios import synthetic as syn

    train = lib.names("train")
    sines = [n for n in train if lib.entry(n).generator == "sines"]
    for axis in syn.AXES:
        # the bands of the sine families tile 0.1-16 rad/s, with several draws in each
        bands = sorted({lib.entry(n).params.omega_rad_s for n in sines
                        if lib.entry(n).variant == axis})
        assert bands[0][0] <= 0.1 and bands[-1][1] >= 16.0, axis
        assert all(a[1] >= b[0] for a, b in zip(bands, bands[1:])), bands
        for lo, hi in bands:
            om = [lib.get(n).params["omega_rad_s"] for n in sines
                  if lib.entry(n).variant == axis and lib.entry(n).params.omega_rad_s == (lo, hi)]
            assert len(om) >= 3 and all(lo <= w <= hi for w in om)
    multi = [lib.get(n) for n in train if lib.entry(n).generator == "multisine"]
    for axis in syn.AXES:
        om = [w for sc in multi for a, c in sc.params["components"].items() if a == axis
              for w in c["omega_rad_s"]]
        assert min(om) < 0.2 and max(om) > 10.0, axis
    w20 = {lib.get(n).params["w20_m_s"] for n in train if lib.entry(n).generator == "dryden"}
    assert len(w20) >= 3
    models = {lib.aircraft[lib.entry(n).generator].model for n in train
              if lib.entry(n).source == "jsbsim"}
    assert len(models) >= 6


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
    # the file's '# family:' header counts (here the family it was exported from)
    assert other.get(name).identical(sc.replace(name="my-rec"))
    with pytest.raises(ScenarioError, match="already exists"):
        other.add_file(p)
    again = other.add_file(p, name="my-rec-2", family="mine")
    assert other.get(again).family == "mine" and other.entry(again).family == "mine"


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
    (lambda d: d["aircraft"]["transport"].update(model="global5000"), "CSV"),
    (lambda d: d["families"]["transport_turn"].update(aircraft="narrowbody"),
     "held-out type"),
    (lambda d: d["aircraft"]["heavy"].update(model="A320"), "held-out type"),
    (lambda d: d["aircraft"]["heavy"].update(split="test"), "aircraft.heavy.split"),
])
def test_config_errors_name_the_key(tmp_path, mutate, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        ScenarioLibrary.from_config(_write(tmp_path, mutate), cache_dir=tmp_path)
