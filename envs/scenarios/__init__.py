"""Aircraft motion scenarios (docs/physics.md §7): synthetic signals, JSBSim-flown manoeuvres and
users' own recordings, as immutable :class:`Scenario` records, organised by
:class:`ScenarioLibrary` (``configs/scenarios.yaml``) into train / validation / held-out splits.

Quick use::

    from washout_gym.envs.scenarios import default_library
    lib = default_library()
    sc = lib.get(lib.names("train")[0]).resample(0.01)
    sc.specific_force   # (N, 3) [m/s², pilot station, body axes x fwd y right z down, g incl.]
"""

from washout_gym.envs.scenarios.cache import GENERATOR_VERSION, ScenarioCache, default_cache_dir
from washout_gym.envs.scenarios.library import SPLITS, ScenarioLibrary, default_library
from washout_gym.envs.scenarios.record import SOURCES, Scenario
from washout_gym.envs.scenarios.recordings import read_recording

__all__ = [
    "GENERATOR_VERSION",
    "SOURCES",
    "SPLITS",
    "Scenario",
    "ScenarioCache",
    "ScenarioLibrary",
    "default_cache_dir",
    "default_library",
    "read_recording",
]
