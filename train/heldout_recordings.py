"""Recordings of the held-out aircraft types that the scenario library does not contain.

``python -m washout_gym.train.heldout_recordings [CONFIG]`` (``make heldout-recordings``)
reads ``configs/recordings/heldout_types.yaml`` (or CONFIG): a list of flights, each an
aircraft profile of the library, a manoeuvre with its parameter ranges (the library's
schema, :data:`washout_gym.envs.scenarios.jsbsim_flight.MANOEUVRES`), a seed, a name and a
family. Each is flown in JSBSim (ranges drawn with the seed), resampled to the config's
``dt_s`` and written as a recording CSV (``docs/recordings.md``: SI columns, ``# name``,
``# family``, ``# source: file`` and ``# params`` headers; the angular-acceleration columns,
optional in the format and unused by the env, are left out to keep the files small). A flight
whose aircraft is not a held-out type is refused: these files are for the final check on
aircraft the agents never saw.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from washout_gym.envs.config import Reader, load_yaml
from washout_gym.envs.config.reader import resolve_config_path
from washout_gym.envs.errors import ConfigError
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.scenarios import jsbsim_flight as jsb

DEFAULT_CONFIG = "recordings/heldout_types.yaml"


def make_recordings(config: str | Path = DEFAULT_CONFIG, progress: bool = True
                    ) -> list[Path]:
    """Fly and write every flight of ``config`` (module docstring); returns the files."""
    from tqdm import tqdm

    path = resolve_config_path(config)
    data, src = load_yaml(path)
    r = Reader(data, src)
    lib = ScenarioLibrary.from_config(path.parent / r.str("library"),
                                      include_recordings=False)
    dt = r.float("dt_s", 1e-3, 1.0)
    digits = r.int("digits", 4, 17)
    out = path.parent / r.str("output")
    flights = r.raw("flights")
    if not isinstance(flights, list) or not flights:
        raise r.error("flights", flights, "a non-empty list of flights")
    r.finish()
    files = []
    for i, item in enumerate(tqdm(flights, desc="flights", disable=not progress)):
        f = Reader(item, src, f"flights[{i}].")
        name, family = f.str("name"), f.str("family")
        key = f.choice("aircraft", sorted(lib.aircraft))
        ac = lib.aircraft[key]
        if not ac.heldout:
            raise f.error("aircraft", key, "a held-out type (an aircraft with split: heldout)")
        man = f.choice("manoeuvre", sorted(jsb.MANOEUVRES))
        seed = f.int("seed", 0, 2**31 - 1)
        spec = jsb.read_manoeuvre_params(man, f.sub("params"))
        f.finish()
        drawn = jsb.draw_params(man, spec, np.random.default_rng([seed, 11]))
        sc = jsb.fly(ac, man, drawn, seed, name=name, family=family).resample(dt)
        if name in lib:
            raise ConfigError(f"{src}: flight {name!r} has the name of a library scenario")
        rec = sc.replace(source="file", angular_accel=None, params={
            "aircraft": ac.model, "manoeuvre": man, "seed": seed, "dt_s": dt,
            "made_by": "python -m washout_gym.train.heldout_recordings", **drawn})
        files.append(rec.to_csv(out / f"{name}.csv", digits=digits))
    return files


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    files = make_recordings(args[0] if args else DEFAULT_CONFIG)
    total = sum(p.stat().st_size for p in files)
    for p in files:
        print(p)
    print(f"{len(files)} recordings, {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
