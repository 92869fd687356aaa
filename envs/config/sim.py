"""How one sim step of the chain is run: the ``sim:`` mapping of an env config."""

from __future__ import annotations

from dataclasses import dataclass, field

from washout_gym.envs.config.motion import FSAAConfig, SPMSConfig, load_fsaa, load_spms
from washout_gym.envs.config.perception import PerceptionConfig, load_perception
from washout_gym.envs.config.reader import Reader
from washout_gym.envs.util.units import G0

LIMIT_METHODS = ("exact", "seed")
TRANSLATIONAL_SCHEMES = ("exact", "seed")
"""The washout's translational schemes (docs/physics.md §4.7): ``exact`` (the default) and the
seed's small-angle ``seed`` scheme."""
BASES = ("spms", "fsaa")
MAX_THREADS = 1024
"""Upper bound of ``sim.threads`` (more than numba has is capped at numba's count)."""


@dataclass(frozen=True)
class SimConfig:
    """How one sim step of the chain (docs/physics.md §3) is run.

    dt: sim step [s]. base: 'spms' (SPMS emulated on the FSAA, the seed's scheme) or 'fsaa'
    (the FSAA on its own limits). limit_method: 'exact' (all legs) or 'seed' (longest and
    shortest leg). stroke_guard: scale a step back so no leg leaves its stroke.
    servo_bandwidth: first-order velocity-loop bandwidth [rad/s]. pilot_head: the pilot's head
    relative to the moving-frame origin [m, cab body axes, z down]. g: gravity [m/s²].
    threads: threads the compiled step may spread a large batch over; 0 (the default) =
    ``$WASHOUT_GYM_THREADS`` if set, else every core numba sees (results do not depend on it).
    translational_scheme: 'exact' (specific force to the fixed frame with the cab attitude,
    gravity added there, high-passed and integrated there, for the pilot's head; the default)
    or 'seed' (the seed's small-angle scheme: gravity removed in body z, body-axis
    accelerations integrated before rotating); docs/physics.md §4.7.
    """

    dt: float = 0.01
    base: str = "spms"
    limit_method: str = "exact"
    stroke_guard: bool = True
    servo_bandwidth: float = 50.0
    pilot_head: tuple[float, float, float] = (0.0, 0.0, -1.0)
    g: float = G0
    spms: SPMSConfig = field(default_factory=lambda: load_spms())
    fsaa: FSAAConfig = field(default_factory=lambda: load_fsaa())
    perception: PerceptionConfig = field(default_factory=lambda: load_perception())
    threads: int = 0
    translational_scheme: str = "exact"


def read_sim_config(r: Reader) -> SimConfig:
    """Read a ``sim:`` mapping (all keys optional; defaults as :class:`SimConfig`)."""
    d = SimConfig.__dataclass_fields__
    dt = r.float("dt", 1e-4, 0.1, default=d["dt"].default)
    base = r.choice("base", BASES, default=d["base"].default)
    method = r.choice("limit_method", LIMIT_METHODS, default=d["limit_method"].default)
    guard = r.bool("stroke_guard", default=d["stroke_guard"].default)
    bw = r.float("servo_bandwidth", 0.0, 1e4, lo_open=True,
                 default=d["servo_bandwidth"].default)
    head = r.vector("pilot_head_m", 3, -10.0, 10.0, default=[0.0, 0.0, -1.0])
    g = r.float("g", 0.0, 100.0, default=G0)
    spms = load_spms(r.path("spms", default="pkg:spms.yaml"))
    fsaa = load_fsaa(r.path("fsaa", default="pkg:fsaa.yaml"))
    perception = load_perception(r.path("perception", default="pkg:perception.yaml"))
    threads = r.int("threads", 0, MAX_THREADS, default=d["threads"].default)
    scheme = r.choice("translational_scheme", TRANSLATIONAL_SCHEMES,
                      default=d["translational_scheme"].default)
    r.finish()
    return SimConfig(dt, base, method, guard, bw, (head[0], head[1], head[2]), g,
                     spms, fsaa, perception, threads, scheme)
