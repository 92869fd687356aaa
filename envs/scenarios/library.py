"""The scenario library: families and named scenarios from ``configs/scenarios.yaml``, their
train / validation / held-out split, lazy memoised building and the JSBSim cache.

Naming: ``<family>-<variant>-s<seed>`` (synthetic seeded families; the variant is an axis or an
axis group), ``<family>-<channel>-k<k>`` (OMCT, unseeded), ``<family>-s<seed>`` (a JSBSim family
with one manoeuvre) or ``<family>-<manoeuvre>-s<seed>`` (an aircraft-class family with several
manoeuvres), and the given name of a recording.

Splits (all in the config, none in code): a family is ``train`` or ``heldout``. Every scenario of
a held-out family is held out. An aircraft profile with ``split: heldout`` is a held-out type:
only held-out families may fly it, and no training profile may use its model. A train family
lists its seeds per split, ``train``, ``validation`` (model selection; reported as split
``train`` with ``validation: true``) and ``heldout``. ``names("train")`` excludes the validation
scenarios. Training and tuning are kept off the held-out set where their configs are read and
where a run starts (:func:`washout_gym.train.common.run_config.check_not_heldout`); model selection
uses the validation split only.

Randomness: the generator of a synthetic scenario is ``numpy.random.default_rng`` of a
``SeedSequence`` of (library seed, CRC-32 of the family, of the variant, the seed): stable across
processes and Python versions.
"""

from __future__ import annotations

import difflib
import itertools
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.config import Reader, load_yaml
from washout_gym.envs.config.env import FAMILY_SPLITS, SCENARIO_SPLITS, SPLITS
from washout_gym.envs.config.paths import resolve_path
from washout_gym.envs.scenarios import dryden as dryden_mod
from washout_gym.envs.scenarios import jsbsim_flight as jsb
from washout_gym.envs.scenarios import memo
from washout_gym.envs.scenarios import synthetic as syn
from washout_gym.envs.scenarios.cache import ScenarioCache, cache_key
from washout_gym.envs.scenarios.record import Scenario
from washout_gym.envs.scenarios.recordings import DEFAULT_MIN_DURATION_S, read_recording
from washout_gym.envs.util.errors import ConfigError, ScenarioError
from washout_gym.envs.util.text import check_name, quote

SYNTHETIC_GENERATORS: tuple[str, ...] = (*syn.GENERATORS, "dryden")


@dataclass(frozen=True)
class Entry:
    """How to make one named scenario. ``split`` is ``train``, ``validation`` or ``heldout``."""

    name: str
    family: str
    source: str
    split: str
    generator: str
    variant: str
    seed: int | None
    params: Any = None
    path: Path | None = None


@dataclass(frozen=True)
class Family:
    """A family of the config: source, generator / aircraft, whole-family split, its names."""

    name: str
    source: str
    split: str
    generator: str
    description: str
    names: tuple[str, ...] = field(default_factory=tuple)


def _rng(library_seed: int, family: str, variant: str, seed: int) -> np.random.Generator:
    words = [library_seed, zlib.crc32(family.encode()), zlib.crc32(variant.encode()), seed]
    return np.random.default_rng(np.random.SeedSequence(words))


def _read_seeds(r: Reader, split: str) -> dict[str, list[int]]:
    """``seeds`` of a family: a list (held-out family) or {train, validation, heldout}."""
    raw = r.raw("seeds")

    def ints(key: str, v: Any) -> list[int]:
        if not isinstance(v, list) or any(isinstance(x, bool) or not isinstance(x, int)
                                          or x < 0 for x in v):
            raise r.error(key, v, "a list of non-negative integers")
        if len(set(v)) != len(v):
            raise r.error(key, v, "a list without repeats")
        return list(v)

    if split == "heldout":
        if not isinstance(raw, list):
            raise r.error("seeds", raw, "a plain list of seeds for a held-out family (all of "
                                        "them held out)")
        return {"train": [], "validation": [], "heldout": ints("seeds", raw)}
    s = Reader(raw, r.source, f"{r.prefix}seeds.")
    out = {k: ints(f"seeds.{k}", s.raw(k, default=[])) for k in SCENARIO_SPLITS}
    s.finish()
    if not out["train"]:
        raise r.error("seeds.train", out["train"], "at least one training seed")
    for a, b in itertools.combinations(SCENARIO_SPLITS, 2):
        both = sorted(set(out[a]) & set(out[b]))
        if both:
            raise r.error(f"seeds.{b}", out[b], f"seeds disjoint from seeds.{a} (both have "
                                                f"{both})")
    return out


class ScenarioLibrary:
    """Registry of scenario families and named scenarios (see the module docstring).

    Build with :meth:`from_config`; scenarios are made on first :meth:`get` and memoised.
    """

    def __init__(self, source: str, library_seed: int, synthetic_dt: float,
                 min_duration_s: float, cache: ScenarioCache,
                 aircraft: Mapping[str, jsb.AircraftProfile]) -> None:
        self.source = source
        self.library_seed = library_seed
        self.synthetic_dt = synthetic_dt
        self.min_duration_s = min_duration_s
        self.cache = cache
        self.aircraft = dict(aircraft)
        self._entries: dict[str, Entry] = {}
        self._families: dict[str, Family] = {}
        self._built: dict[str, Scenario] = {}

    # -- construction -----------------------------------------------------------------------

    @classmethod
    def from_config(cls, path: str | Path = "pkg:scenarios.yaml",
                    cache_dir: str | Path | None = None, *,
                    include_recordings: bool = True) -> ScenarioLibrary:
        """Read the library config (strict; errors name file, key, value, allowed).

        ``cache_dir`` overrides the JSBSim cache folder; ``include_recordings=False`` skips the
        config's recording files (used when (re)generating the shipped example)."""
        data, src = load_yaml(path)
        r = Reader(data, src)
        r.str("name")
        r.str("description", default="")
        seed = r.int("library_seed", 0, 2**31 - 1)
        dt = r.float("synthetic_dt_s", 1e-4, 0.1)
        rec = r.sub("recordings")
        min_dur = rec.float("min_duration_s", 0.0, 3600.0, default=DEFAULT_MIN_DURATION_S)
        files = rec.raw("files", default=[])
        if not isinstance(files, list):
            raise rec.error("files", files, "a list of {path, split[, name, family]}")
        ac_r = r.sub("aircraft")
        aircraft = {k: jsb.read_profile(k, ac_r.sub(k)) for k in ac_r.keys()}
        ac_r.finish()
        _check_heldout_types(aircraft, src)
        lib = cls(src, seed, dt, min_dur, ScenarioCache(cache_dir), aircraft)
        fam_r = r.sub("families")
        for fname in fam_r.keys():
            lib._add_family(fname, fam_r.sub(fname))
        fam_r.finish()
        for i, item in enumerate(files):
            it = Reader(item, src, f"recordings.files[{i}].", r.base)
            p = Path(resolve_path(it.path("path", what="recording")))
            split = it.choice("split", SCENARIO_SPLITS)
            name = it.str("name") if it.has("name") else None
            # without a family key the file's own '# family:' header counts (else recordings)
            family = it.str("family") if it.has("family") else None
            it.finish()
            known = family if family is not None else _csv_family(p)
            if include_recordings and name is not None and known is not None:
                lib._add_recording(p, split, name, known)   # read on first use
            elif include_recordings:
                lib.add_file(p, split=split, name=name, family=family)
        rec.finish()
        r.finish()
        return lib

    def _add(self, e: Entry) -> None:
        try:
            check_name(e.name, "scenario name")
        except ValueError as exc:
            raise ConfigError(f"{self.source}: family {quote(e.family)}: {exc}") from None
        if e.name in self._entries:
            raise ConfigError(f"{self.source}: scenario name {e.name!r} is defined twice "
                              f"(families {self._entries[e.name].family!r} and {e.family!r})")
        self._entries[e.name] = e

    def _add_family(self, fname: str, r: Reader) -> None:
        if not isinstance(fname, str) or not fname.replace("_", "").isalnum():
            raise ConfigError(f"{self.source}: family name {quote(fname)}: use letters, digits and "
                              f"'_' only")
        source = r.choice("source", ["synthetic", "jsbsim"])
        split = r.choice("split", FAMILY_SPLITS)
        desc = r.str("description", default="")
        names: list[str] = []
        if source == "synthetic":
            gen = r.choice("generator", SYNTHETIC_GENERATORS)
            if gen == "omct":
                channels = r.raw("channels")
                ks = r.raw("k")
                if not isinstance(channels, list) or any(c not in syn.AXES for c in channels):
                    raise r.error("channels", channels, f"a list of axes from {list(syn.AXES)}")
                if not isinstance(ks, list) or any(isinstance(k, bool) or not isinstance(k, int)
                                                   or not -10 <= k <= 10 for k in ks):
                    raise r.error("k", ks, "a list of integers in [-10, 10]")
                variants = syn.omct_variants(channels, ks)
                params = syn.read_params(gen, r.sub("params"), variants)
                if split != "heldout":
                    raise r.error("split", split, "'heldout' for the OMCT family (a test set)")
                for v in variants:
                    e = Entry(f"{fname}-{v}", fname, "synthetic", "heldout", gen, v, None, params)
                    self._add(e)
                    names.append(e.name)
            else:
                variants = r.raw("variants")
                if not isinstance(variants, list) or not variants or \
                        any(not isinstance(v, str) for v in variants):
                    raise r.error("variants", variants, "a non-empty list of names")
                seeds = _read_seeds(r, split)
                sub = r.sub("params")
                params = (dryden_mod.read_params(sub, variants) if gen == "dryden"
                          else syn.read_params(gen, sub, variants))
                names += self._seeded(fname, "synthetic", gen, variants, seeds, params)
        else:
            ac = r.str("aircraft")
            if ac not in self.aircraft:
                raise r.error("aircraft", ac, f"one of the aircraft {sorted(self.aircraft)}")
            if self.aircraft[ac].heldout and split != "heldout":
                raise r.error("aircraft", ac, f"an aircraft that is not a held-out type ({ac!r}, "
                                              f"model {self.aircraft[ac].model}, has split: "
                                              f"heldout, so it flies in held-out families only)")
            gen = ac
            m_r = r.sub("manoeuvres")
            specs = {m: jsb.read_manoeuvre_params(m, m_r.sub(m)) if m in jsb.MANOEUVRES
                     else jsb.read_manoeuvre_params(m, m_r) for m in m_r.keys()}
            m_r.finish()
            if not specs:
                raise r.error("manoeuvres", {}, f"at least one of {sorted(jsb.MANOEUVRES)}")
            seeds = _read_seeds(r, split)
            names += self._seeded(fname, "jsbsim", ac, list(specs), seeds, specs)
        r.finish()
        self._families[fname] = Family(fname, source, split, gen, desc, tuple(names))

    def _seeded(self, fname: str, source: str, gen: str, variants: list[str],
                seeds: dict[str, list[int]], params: Any) -> list[str]:
        names = []
        single = source == "jsbsim" and len(variants) == 1
        for v in variants:
            for split in SCENARIO_SPLITS:
                for s in seeds[split]:
                    name = f"{fname}-s{s}" if single else f"{fname}-{v}-s{s}"
                    p = params[v] if source == "jsbsim" else params
                    self._add(Entry(name, fname, source, split, gen, v, s, p))
                    names.append(name)
        return names

    def add_file(self, path: str | Path, split: str = "heldout", name: str | None = None,
                 family: str | None = None) -> str:
        """Validate a recording now and add it under ``name`` (default: its ``# name:`` or
        file stem) to ``split``, in ``family`` (default: its ``# family:``, else
        ``recordings``). Returns the name."""
        if split not in SCENARIO_SPLITS:
            raise ScenarioError(f"add_file: split {quote(split)} is not one of "
                                f"{list(SCENARIO_SPLITS)}")
        sc = read_recording(path, min_duration_s=self.min_duration_s, name=name, family=family)
        e = Entry(sc.name, sc.family, sc.source, split, "file", "", None, None, Path(path))
        if sc.name in self._entries:
            raise ScenarioError(f"add_file: a scenario named {sc.name!r} already exists; pass "
                                f"name=...")
        self._entries[sc.name] = e
        self._built[sc.name] = sc
        self._add_to_file_family(sc.family, split, sc.name)
        return sc.name

    def _add_recording(self, path: Path, split: str, name: str, family: str) -> None:
        """A named recording of the config, registered without reading it: it is read and
        validated when first built (:meth:`get`), so a library (and an env) that never draws
        it never pays for it."""
        self._add(Entry(name, family, "file", split, "file", "", None, None, path))
        self._add_to_file_family(family, split, name)

    def _add_to_file_family(self, family: str, split: str, name: str) -> None:
        fam = self._families.get(family)
        if fam is None:
            self._families[family] = Family(family, "file", split, "file", "users' recordings",
                                            (name,))
        else:
            self._families[family] = Family(fam.name, fam.source, fam.split, fam.generator,
                                            fam.description, (*fam.names, name))

    # -- queries ----------------------------------------------------------------------------

    def names(self, split: str = "all") -> list[str]:
        """Sorted names in ``split`` (``train`` excludes the validation scenarios)."""
        if split not in SPLITS:
            raise ScenarioError(f"unknown split {split!r}; allowed: {list(SPLITS)}")
        return sorted(n for n, e in self._entries.items() if split in ("all", e.split))

    def families(self) -> dict[str, Family]:
        """The families by name (a copy), with users' recording families added by import."""
        return dict(self._families)

    def entry(self, name: str) -> Entry:
        """The :class:`Entry` of scenario ``name``; a :class:`ScenarioError` with close matches
        for an unknown name."""
        try:
            return self._entries[name]
        except KeyError:
            close = difflib.get_close_matches(name, list(self._entries), n=5, cutoff=0.5)
            hint = f"; close matches: {close}" if close else ""
            raise ScenarioError(f"unknown scenario {name!r}{hint}. List all with "
                                f"`washout-gym scenarios list`") from None

    def split_of(self, name: str) -> str:
        """``train``, ``validation`` or ``heldout``."""
        return self.entry(name).split

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    # -- building ---------------------------------------------------------------------------

    def get(self, name: str) -> Scenario:
        """The scenario ``name`` (built on first use, memoised; JSBSim traces cached on disk)."""
        sc = self._built.get(name)
        if sc is None:
            sc = self._make(self.entry(name))
            self._built[name] = sc
        return sc

    def memo_key(self, name: str) -> str | None:
        """The key of scenario ``name`` in the process-wide memo of resampled samples
        (:mod:`.memo`): a synthetic scenario's digest of what it is made from; a JSBSim
        flight's, its cache entry's key and that file's identity (path, size, modification
        time), or None while the entry is not on disk; None for a recording file, which is
        read each time."""
        e = self.entry(name)
        if e.generator == "file":
            return None
        if e.source == "synthetic":
            return memo.synthetic_key(self.library_seed, self.synthetic_dt, e.name, e.family,
                                      e.generator, e.variant, e.seed, e.params)
        key = cache_key(self._flight(e)[1])
        p = self.cache.path(e.name, key)
        try:
            st = p.stat()
        except OSError:
            return None
        return memo.flight_key(key, e.family, str(p.resolve()), st.st_size, st.st_mtime_ns)

    def _flight(self, e: Entry) -> tuple[dict[str, Any], dict[str, Any]]:
        """A JSBSim entry's drawn parameters and the parts of its cache key."""
        assert e.seed is not None
        rng = _rng(self.library_seed, e.family, e.variant, e.seed)
        drawn = jsb.draw_params(e.variant, e.params, rng)
        parts = {"aircraft": _profile_dict(self.aircraft[e.generator]), "manoeuvre": e.variant,
                 "params": drawn, "seed": e.seed, "jsbsim": jsb.jsbsim_version(),
                 "name": e.name}
        return drawn, parts

    def _make(self, e: Entry) -> Scenario:
        if e.generator == "file":
            assert e.path is not None
            return read_recording(e.path, min_duration_s=self.min_duration_s, name=e.name,
                                  family=e.family)
        if e.source == "synthetic":
            seed = e.seed if e.seed is not None else 0
            rng = _rng(self.library_seed, e.family, e.variant, seed)
            fn = dryden_mod.dryden if e.generator == "dryden" else syn.GENERATORS[e.generator]
            sc = fn(e.name, e.family, e.variant, rng, e.params, self.synthetic_dt)
            return sc.replace(params={**sc.params, "generator": e.generator, "seed": e.seed})
        ac = self.aircraft[e.generator]
        assert e.seed is not None
        drawn, parts = self._flight(e)
        seed = int(e.seed)

        def make() -> Scenario:
            return jsb.fly(ac, e.variant, drawn, seed, name=e.name, family=e.family)

        return self.cache.get_or_make(e.name, parts, make)

    def build_all(self, progress: bool = True, split: str = "all") -> dict[str, Scenario]:
        """Build (or load) every scenario of ``split``, reporting progress (a bar on a
        terminal, plain lines in a log: :mod:`washout_gym.envs.util.progress`)."""
        from washout_gym.envs.util.progress import track

        return {n: self.get(n) for n in track(self.names(split), "scenarios", "scenarios",
                                              enabled=progress, leave=False)}


def _csv_family(path: Path) -> str | None:
    """The family a CSV recording's ``# family:`` header gives (``recordings`` without one),
    read from the comment lines before its header only; None for another kind of file or one
    that cannot be read (it is then read whole, which reports the problem)."""
    if path.suffix.lower() != ".csv":
        return None
    try:
        with path.open(encoding="utf-8") as fh:
            for raw in fh:
                line = raw.strip()
                if not line:
                    continue
                if not line.startswith("#"):
                    break
                key, sep, value = line[1:].partition(":")
                if sep and key.strip() == "family" and value.strip():
                    return value.strip()
    except (OSError, UnicodeDecodeError):
        return None
    return "recordings"


def _profile_dict(ac: jsb.AircraftProfile) -> dict[str, Any]:
    """The profile as a cache-key part: every field that changes a flight (not ``heldout``)."""
    from dataclasses import asdict

    d = asdict(ac)
    d.pop("heldout")
    return d


def _check_heldout_types(aircraft: Mapping[str, jsb.AircraftProfile], src: str) -> None:
    """A held-out type's JSBSim model may not also be flown under a training profile."""
    held = {ac.model: k for k, ac in aircraft.items() if ac.heldout}
    for k, ac in aircraft.items():
        if not ac.heldout and ac.model in held:
            raise ConfigError(f"{src}: key 'aircraft.{k}': model {ac.model!r} is the held-out "
                              f"type of 'aircraft.{held[ac.model]}'; a held-out type may not "
                              f"be flown by a training profile")


_DEFAULT: ScenarioLibrary | None = None


def default_library() -> ScenarioLibrary:
    """The library of the shipped ``configs/scenarios.yaml`` (memoised per process; cache in
    ``$WASHOUT_GYM_CACHE`` or the user cache folder)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = ScenarioLibrary.from_config()
    return _DEFAULT
