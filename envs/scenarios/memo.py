"""A process-wide memo of the resampled scenarios an env's bank reads, so that building a
second environment (a benchmark's, a test's, an evaluation's) does not generate, read and
resample them again.

Every env construction builds its scenario bank: for the default training pool that is 120
synthetic scenarios generated (Dryden gusts, sines, steps, ...) and 42 JSBSim flights read from
the scenario cache, each validated and resampled to the sim step, about 2 s of a 3 s
construction; a process that built several envs paid it each time. :data:`SAMPLES` holds a
scenario's ``(n, 6)`` read-only samples at a sim step under a key of what they are made of:

- a synthetic scenario is a pure function of its library entry (name, family, generator,
  variant, seed, parameters), the library seed and the synthesis step: :func:`synthetic_key`
  digests exactly those;
- a JSBSim flight is its scenario-cache entry (:mod:`.cache`): :func:`flight_key` digests the
  entry's key and the entry file's path, size and modification time, so an entry written
  again (regenerated after damage) is read again;
- :func:`samples_key` adds the sim step and the reading limits in force
  (:func:`~washout_gym.envs.util.reading.current_limits`), so a construction under tighter
  limits takes the checked path again.

On a hit nothing of the scenario is read or built (a flight's entry file is only looked up).
A recording file is never memoised: it is read and validated each time (it may have been
edited). :meth:`~.library.ScenarioLibrary.get` (the whole scenario, e.g. for the evaluation)
builds or loads it as before.

Size: the memo holds at most :data:`MAX_BYTES` of samples (least recently used dropped first),
memory the process keeps beside its banks; ``$WASHOUT_GYM_MEMO_MB`` sets the bound in MiB (0
turns the memo off).
"""

from __future__ import annotations

import hashlib
import math
import os
from typing import Any

from washout_gym.envs.util.lru import BoundedLRU
from washout_gym.envs.util.reading import current_limits

MEMO_ENV = "WASHOUT_GYM_MEMO_MB"
"""Environment variable: the bound of the memo [MiB]; 0 turns it off."""

MAX_BYTES = 256 * 2**20
"""Default bound of the memo [bytes] (the default training pool's samples at 0.01 s take
33 MB)."""

VERSION = "memo/1"
"""Part of every key; bump it when what a key covers changes."""


def _bound() -> int:
    """The memo's bound [bytes]: ``$WASHOUT_GYM_MEMO_MB`` [MiB] if set, else :data:`MAX_BYTES`."""
    raw = os.environ.get(MEMO_ENV, "").strip()
    if not raw:
        return MAX_BYTES
    try:
        mb = float(raw)
    except ValueError:
        mb = math.nan
    if not (math.isfinite(mb) and mb >= 0.0):
        raise ValueError(f"${MEMO_ENV}={raw!r}: expected a finite number of MiB >= 0 (0 turns "
                         f"the scenario memo off)")
    return int(mb * 2**20)


SAMPLES = BoundedLRU(_bound)
"""``(n, 6)`` read-only samples (specific force [m/s²], then angular rate [rad/s]) of a
synthetic scenario or a JSBSim flight resampled to a sim step, by :func:`samples_key`; sizes
in bytes, bounded by :func:`_bound`."""


def synthetic_key(library_seed: int, synthetic_dt: float, name: str, family: str,
                  generator: str, variant: str, seed: int | None, params: Any) -> str:
    """The digest of everything a synthetic scenario is made from (its parameters by their
    ``repr``: frozen dataclasses of numbers, tuples and dicts, whose floats ``repr`` writes
    exactly)."""
    text = repr((VERSION, int(library_seed), float(synthetic_dt).hex(), name, family,
                 generator, variant, seed, params))
    return hashlib.sha256(text.encode()).hexdigest()


def flight_key(cache_key: str, family: str, path: str, size: int, mtime_ns: int) -> str:
    """The key of a JSBSim flight's samples: its cache entry's key and the entry file's
    identity, so that an entry written again (regenerated after damage) is read again."""
    text = repr((VERSION, "jsbsim", cache_key, family, path, int(size), int(mtime_ns)))
    return hashlib.sha256(text.encode()).hexdigest()


def samples_key(scenario_key: str, dt: float) -> str:
    """The key of a scenario's samples resampled to ``dt`` [s] under the reading limits in
    force."""
    text = repr((scenario_key, float(dt).hex(), current_limits()))
    return hashlib.sha256(text.encode()).hexdigest()
