"""Recordings flown in JSBSim that the scenario library does not contain.

``python -m washout_gym.train.scenarios.fly_recordings [CONFIG...]`` (``make recordings``) reads
flight lists (default: ``configs/recordings/heldout_types.yaml``, the held-out aircraft types'
flights for the final check on aircraft the agents never saw, and
``configs/recordings/example.yaml``, the shipped example recording). Each flight is an
aircraft profile of the library, a manoeuvre with its parameter ranges (the library's schema,
:data:`washout_gym.envs.scenarios.jsbsim_flight.MANOEUVRES`), a seed, a name, a family and
optionally a file name. It is flown in JSBSim (ranges drawn with the seed), resampled to the
config's ``dt_s`` and written as a recording CSV (``docs/recordings.md``: SI columns,
``# name``, ``# family``, ``# source: file`` and ``# params`` headers; the angular
accelerations, optional in the format and unused by the env, only with
``angular_accel: true``). With ``heldout_types_only: true`` (the default) a flight of an
aircraft that is not a held-out type is refused.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from washout_gym.envs.config import Reader, load_yaml
from washout_gym.envs.config.reader import resolve_config_path
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.scenarios import jsbsim_flight as jsb
from washout_gym.envs.util.errors import ConfigError

DEFAULT_CONFIGS = ("recordings/heldout_types.yaml", "recordings/example.yaml")


def make_recordings(config: str | Path = DEFAULT_CONFIGS[0], progress: bool = True
                    ) -> list[Path]:
    """Fly and write every flight of ``config`` (module docstring); returns the files."""
    from washout_gym.envs.util.progress import Progress

    path = resolve_config_path(config)
    data, src = load_yaml(path)
    r = Reader(data, src)
    lib = ScenarioLibrary.from_config(path.parent / r.str("library"),
                                      include_recordings=False)
    dt = r.float("dt_s", 1e-3, 1.0)
    digits = r.int("digits", 4, 17)
    out = path.parent / r.str("output")
    heldout_only = r.bool("heldout_types_only", default=True)
    accel = r.bool("angular_accel", default=False)
    flights = r.raw("flights")
    if not isinstance(flights, list) or not flights:
        raise r.error("flights", flights, "a non-empty list of flights")
    r.finish()
    files = []
    bar = Progress(len(flights), "flights", "flights", enabled=progress)
    for i, item in enumerate(flights):
        f = Reader(item, src, f"flights[{i}].")
        name, family = f.str("name"), f.str("family")
        key = f.choice("aircraft", sorted(lib.aircraft))
        ac = lib.aircraft[key]
        if heldout_only and not ac.heldout:
            raise f.error("aircraft", key, "a held-out type (an aircraft with split: heldout)")
        man = f.choice("manoeuvre", sorted(jsb.MANOEUVRES))
        seed = f.int("seed", 0, 2**31 - 1)
        spec = jsb.read_manoeuvre_params(man, f.sub("params"))
        file = f.str("file", default=f"{name}.csv")
        f.finish()
        drawn = jsb.draw_params(man, spec, np.random.default_rng([seed, 11]))
        sc = jsb.fly(ac, man, drawn, seed, name=name, family=family).resample(dt)
        if name in lib:
            raise ConfigError(f"{src}: flight {name!r} has the name of a library scenario")
        rec = sc.replace(source="file", angular_accel=sc.angular_accel if accel else None,
                         params={"aircraft": ac.model, "manoeuvre": man, "seed": seed,
                                 "dt_s": dt, "made_by": "python -m "
                                 "washout_gym.train.scenarios.fly_recordings", **drawn})
        files.append(rec.to_csv(out / file, digits=digits))
        bar.update(1)
    bar.close()
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """Fly and write the recordings of each config in ``argv`` (default
    :data:`DEFAULT_CONFIGS`), printing the files and their total size; exit status 0."""
    args = list(sys.argv[1:] if argv is None else argv)
    for config in args or DEFAULT_CONFIGS:
        files = make_recordings(config)
        total = sum(p.stat().st_size for p in files)
        for p in files:
            print(p)
        print(f"{config}: {len(files)} recordings, {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
