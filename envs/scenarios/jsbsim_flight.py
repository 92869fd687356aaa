"""Scripted manoeuvres flown headless in JSBSim (docs/physics.md §7, second source).

A flight is: a fresh ``FGFDMExec(None)`` (bundled aircraft data, offline; a fresh instance per
flight is bit-for-bit deterministic, reset-and-retrim is not), initial conditions, a trim, then
a scripted pilot (simple PD loops, below) flying the manoeuvre at JSBSim's 120 Hz. Controls are
applied as OFFSETS from the post-trim values (trim leaves aileron / rudder non-zero; zeroing
them can roll the aircraft over).

Recorded per step, converted to SI (1 ft = 0.3048 m):
- specific force at the pilot station ``accelerations/a-pilot-{x,y,z}-ft_sec2`` x 0.3048
  [m/s², body axes x fwd, y right, z down, gravity included; trimmed level flight gives about
  (g sin(theta), 0, -g cos(theta)) since the body x axis is pitched up by theta];
- body rates ``velocities/{p,q,r}-rad_sec`` [rad/s], angular accelerations
  ``accelerations/{p,q,r}dot-rad_sec2`` [rad/s²], attitude ``attitude/{phi,theta,psi}-rad``
  [rad] (psi unwrapped).

Sign conventions measured on the bundled models: elevator-cmd-norm > 0 pitches nose down,
aileron-cmd-norm > 0 rolls right, rudder-cmd-norm > 0 yaws left.

Manoeuvres: ``level``, ``turn`` (coordinated entry, hold, exit), ``takeoff`` (roll and
rotation), ``engine_failure`` (one engine cut after V1, heading held with rudder),
``go_around`` (from a stabilised approach), ``landing`` (approach, exponential flare on sink
rate, touchdown, roll-out; JSBSim's gear gives a short touchdown spike, about 3 g for some
50 ms on the 787-8 at 1 m/s sink),
``turbulence`` (JSBSim's MIL-spec turbulence, ``atmosphere/turb-type`` = 3, seeded).

Safety: every flight runs inside a temporary working directory (nothing is written to the
caller's cwd); every model of the shipped library opens no sockets and writes no files
(:func:`model_side_effects`, checked by a test for each configured aircraft); the bundled 737
opens sockets, c172x and global5000 write CSV files: all three are refused
(:data:`REFUSED_MODELS`). A trim failure draws a new initial speed (within 3 %)
up to ``TRIM_ATTEMPTS`` times, then raises :class:`ScenarioError`.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.config import Reader
from washout_gym.envs.config.env import FAMILY_SPLITS
from washout_gym.envs.scenarios.record import Scenario
from washout_gym.envs.util.errors import ConfigError, ScenarioError
from washout_gym.envs.util.units import DEG, FT

KT = 1852.0 / 3600.0
"""One knot [m/s]."""

TRIM_ATTEMPTS = 4
GROUND_SETTLE_STEPS = 120
FLARE_GAIN = 0.15
"""Flare: pitch command [rad] per m/s of sink-rate error."""
REFUSED_MODELS = {"737": "opens TCP/UDP sockets once it runs",
                  "c172x": "writes a CSV into the cwd",
                  "global5000": "writes a CSV into the cwd"}
"""Bundled models that must not be flown, and why (found by :func:`model_side_effects`)."""


@functools.lru_cache(maxsize=1)
def bundled_models() -> tuple[str, ...]:
    """The aircraft models the installed ``jsbsim`` package ships (``aircraft/<m>/<m>.xml``
    beside it: what ``FGFDMExec(None)`` loads), found without importing it; empty if jsbsim
    is not installed (then no flight can be flown and none is checked here)."""
    spec = importlib.util.find_spec("jsbsim")
    if spec is None or not spec.submodule_search_locations:
        return ()
    root = Path(next(iter(spec.submodule_search_locations))) / "aircraft"
    try:
        return tuple(sorted(d.name for d in root.iterdir() if (d / f"{d.name}.xml").is_file()))
    except OSError:
        return ()

AIRCRAFT_CLASSES: tuple[str, ...] = ("transport", "light", "fighter", "trainer")

MANOEUVRES: dict[str, dict[str, tuple[str, float, float]]] = {
    # key -> (kind, lo, hi); kind "float" (a number), "range" ([lo, hi], drawn uniformly),
    # "choice:cruise|low" (a flight condition)
    "level": {"duration_s": ("float", 5.0, 600.0), "condition": ("cond", 0, 0)},
    "turn": {"duration_s": ("float", 5.0, 600.0), "condition": ("cond", 0, 0),
             "entry_s": ("range", 0.0, 30.0), "bank_deg": ("range", 0.0, 75.0),
             "roll_rate_deg_s": ("float", 1.0, 60.0), "hold_s": ("range", 0.0, 120.0)},
    "takeoff": {"duration_s": ("float", 5.0, 600.0), "headwind_kts": ("range", -15.0, 40.0),
                "vr_offset_kts": ("range", -20.0, 20.0)},
    "engine_failure": {"duration_s": ("float", 5.0, 600.0),
                       "headwind_kts": ("range", -15.0, 40.0),
                       "fail_offset_kts": ("range", 0.0, 30.0),
                       "reaction_s": ("range", 0.0, 5.0)},
    "go_around": {"duration_s": ("float", 5.0, 600.0), "start_agl_ft": ("float", 100.0, 5000.0),
                  "initiate_s": ("range", 0.0, 60.0), "pitch_up_deg": ("range", 0.0, 25.0)},
    "landing": {"duration_s": ("float", 5.0, 600.0), "start_agl_ft": ("float", 30.0, 1000.0),
                "flare_agl_ft": ("range", 5.0, 150.0), "flare_pitch_deg": ("range", 0.0, 10.0)},
    "turbulence": {"duration_s": ("float", 5.0, 600.0), "condition": ("cond", 0, 0),
                   "w20_kts": ("range", 0.0, 90.0), "severity": ("range", 1.0, 7.0)},
}
"""Parameter schema of each manoeuvre (read strictly from the family's ``params``)."""


# ---------------------------------------------------------------------------------------------
# Aircraft profiles (config)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Condition:
    """A trim condition: altitude above the (sea-level) runway [ft] and calibrated airspeed
    [kt] (JSBSim's input units; SI: x 0.3048 m, x 0.514444 m/s)."""

    altitude_ft: float
    speed_kts: float


@dataclass(frozen=True)
class Gains:
    """Scripted-pilot gains, normalised control per SI unit: roll (aileron per rad of bank
    error, per rad/s of roll rate), pitch (elevator per rad, per rad/s), yaw (rudder per rad of
    sideslip), heading (rudder per rad, per rad/s; on the ground and
    after an engine failure), altitude (pitch command [rad] per m of altitude error and per m/s
    of climb rate), speed (throttle per m/s of speed error)."""

    roll: tuple[float, float]
    pitch: tuple[float, float]
    yaw: float
    heading: tuple[float, float]
    altitude: tuple[float, float]
    speed: float


@dataclass(frozen=True)
class AircraftProfile:
    """One aircraft: JSBSim model name, class, conditions, takeoff and approach data, gains.

    ``heldout``: a held-out type (``split: heldout`` in the config), which the library lets
    fly in held-out families only. It does not change a flight, so it is not part of the
    cache key."""

    key: str
    model: str
    aircraft_class: str
    cruise: Condition
    low: Condition
    approach_kts: float
    approach_flaps: float
    vr_kts: float
    v1_kts: float
    takeoff_start_kts: float
    takeoff_flaps: float
    rotate_pitch_deg: float
    rotate_rate_deg_s: float
    engines: int
    gains: Gains
    heldout: bool = False


def read_profile(key: str, r: Reader) -> AircraftProfile:
    """Read one ``aircraft.<key>`` mapping."""
    model = r.str("model")
    if model in REFUSED_MODELS:
        raise r.error("model", model, f"a bundled JSBSim model other than {sorted(REFUSED_MODELS)}"
                                      f" ({model} {REFUSED_MODELS[model]})")
    known = bundled_models()
    if known and model not in known:  # a name JSBSim does not ship (or a path) never reaches it
        raise r.error("model", model, f"one of the aircraft models bundled with JSBSim (their "
                                      f"folder names, case-sensitive; "
                                      f"{sorted(REFUSED_MODELS)} refused): "
                                      f"{[m for m in known if m not in REFUSED_MODELS]}")

    def cond(k: str) -> Condition:
        c = r.sub(k)
        out = Condition(c.float("altitude_ft", 0.0, 45000.0),
                        c.float("speed_kts", 10.0, 800.0))
        c.finish()
        return out

    cls = r.choice("class", list(AIRCRAFT_CLASSES))
    heldout = r.choice("split", FAMILY_SPLITS, default="train") == "heldout"
    cruise, low = cond("cruise"), cond("low")
    a = r.sub("approach")
    approach_kts = a.float("speed_kts", 10.0, 300.0)
    approach_flaps = a.float("flaps_norm", 0.0, 1.0)
    a.finish()
    t = r.sub("takeoff")
    vr = t.float("vr_kts", 10.0, 300.0)
    v1 = t.float("v1_kts", 10.0, 300.0)
    start = t.float("start_kts", 0.0, 300.0)
    flaps = t.float("flaps_norm", 0.0, 1.0)
    rp = t.float("rotate_pitch_deg", 0.0, 25.0)
    rr = t.float("rotate_rate_deg_s", 0.1, 10.0)
    t.finish()
    g = r.sub("gains")
    def pair(key: str, hi: float) -> tuple[float, float]:
        a, b = g.vector(key, 2, 0.0, hi)
        return float(a), float(b)

    gains = Gains(pair("roll", 100.0), pair("pitch", 100.0), g.float("yaw", 0.0, 100.0),
                  pair("heading", 100.0), pair("altitude", 10.0), g.float("speed", 0.0, 10.0))
    g.finish()
    engines = r.int("engines", 1, 8)
    r.finish()
    return AircraftProfile(key, model, cls, cruise, low, approach_kts, approach_flaps, vr, v1,
                           start, flaps, rp, rr, engines, gains, heldout)


def read_manoeuvre_params(manoeuvre: str, r: Reader) -> dict[str, Any]:
    """Read a JSBSim family's ``params`` for ``manoeuvre`` against :data:`MANOEUVRES`."""
    if manoeuvre not in MANOEUVRES:
        raise ConfigError(f"{r.source}: unknown manoeuvre {manoeuvre!r}; allowed: "
                          f"{sorted(MANOEUVRES)}")
    out: dict[str, Any] = {}
    for key, (kind, lo, hi) in MANOEUVRES[manoeuvre].items():
        if kind == "float":
            out[key] = r.float(key, lo, hi)
        elif kind == "range":
            v = r.vector(key, 2, lo, hi)
            if v[0] > v[1]:
                raise r.error(key, list(v), "[low, high] with low <= high")
            out[key] = [v[0], v[1]]
        else:
            out[key] = r.choice(key, ["cruise", "low"])
    r.finish()
    return out


def draw_params(manoeuvre: str, spec: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Draw the ranges of ``spec`` (uniform) into one flight's parameters; a turn also draws
    its direction (+1 right, -1 left)."""
    out: dict[str, Any] = {}
    for key in MANOEUVRES[manoeuvre]:
        v = spec[key]
        out[key] = float(rng.uniform(v[0], v[1])) if isinstance(v, list) else v
    if manoeuvre == "turn":
        out["direction"] = 1 if rng.random() < 0.5 else -1
    return out


# ---------------------------------------------------------------------------------------------
# Flying
# ---------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _in_temp_dir() -> Iterator[None]:
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="washout-gym-jsbsim-") as tmp:
        os.chdir(tmp)
        try:
            yield
        finally:
            os.chdir(old)


def _new_fdm(model: str) -> Any:
    os.environ["JSBSIM_DEBUG"] = "0"
    import jsbsim

    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    if not fdm.load_model(model):
        raise ScenarioError(f"JSBSim could not load the bundled aircraft {model!r}")
    return fdm


def model_side_effects(model: str, steps: int = 240) -> tuple[int | None, list[str]]:
    """What loading and flying ``model`` does besides flying: ``(sockets, files)``, the number
    of network sockets the process holds open after ``steps`` JSBSim steps from an in-flight
    initial condition (None where ``/proc/self/fd`` cannot be read, i.e. not on Linux), and the
    files it wrote into its (temporary) working directory. Both must be empty for a model the
    library flies: a model's ``<output>`` elements open sockets or write CSV files only once it
    runs, so a load alone shows nothing."""

    def sockets() -> int | None:
        try:
            fds = os.listdir("/proc/self/fd")
        except OSError:
            return None
        n = 0
        for fd in fds:
            with contextlib.suppress(OSError):
                n += os.readlink(f"/proc/self/fd/{fd}").startswith("socket:")
        return n

    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="washout-gym-jsbsim-check-") as tmp:
        os.chdir(tmp)
        try:
            before = sockets()
            fdm = _new_fdm(model)
            fdm["ic/h-agl-ft"] = 3000.0
            fdm["ic/vc-kts"] = 150.0
            fdm.run_ic()
            for _ in range(steps):
                fdm.run()
            after = sockets()
            files = sorted(str(Path(root, f).relative_to(tmp))
                           for root, _, fs in os.walk(tmp) for f in fs)
            del fdm
        finally:
            os.chdir(old)
    opened = None if before is None or after is None else after - before
    return opened, files


def jsbsim_version() -> str:
    """The installed JSBSim's version string (recorded in every JSBSim scenario's params)."""
    import jsbsim

    return str(jsbsim.__version__)


def _ramp(t: float, t0: float, rate: float, target: float) -> float:
    """From 0 at t0 towards ``target`` at |rate| per second, then held."""
    if t <= t0:
        return 0.0
    return math.copysign(min(abs(target), rate * (t - t0)), target)


class _Pilot:
    """PD loops around the trim, every output an offset from the post-trim control."""

    def __init__(self, fdm: Any, ac: AircraftProfile) -> None:
        self.f = fdm
        self.g = ac.gains
        self.trim = {k: fdm[k] for k in ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm",
                                         "fcs/rudder-cmd-norm")}
        self.thr = [fdm[f"fcs/throttle-cmd-norm[{i}]"] for i in range(ac.engines)]
        self.theta0 = fdm["attitude/theta-rad"]
        self.h0 = fdm["position/h-sl-ft"] * FT
        self.psi0 = fdm["attitude/psi-rad"]

    def set(self, key: str, offset: float) -> None:
        self.f[key] = float(np.clip(self.trim[key] + offset, -1.0, 1.0))

    def bank(self, phi_cmd: float) -> None:
        kphi, kp = self.g.roll
        e = phi_cmd - self.f["attitude/phi-rad"]
        self.set("fcs/aileron-cmd-norm", kphi * e - kp * self.f["velocities/p-rad_sec"])

    def pitch(self, theta_cmd: float) -> None:
        kth, kq = self.g.pitch
        e = theta_cmd - self.f["attitude/theta-rad"]
        # elevator > 0 is nose down
        self.set("fcs/elevator-cmd-norm", -(kth * e - kq * self.f["velocities/q-rad_sec"]))

    def hold_altitude(self, extra: float = 0.0) -> None:
        kh, khd = self.g.altitude
        h = self.f["position/h-sl-ft"] * FT
        hdot = self.f["velocities/h-dot-fps"] * FT
        cmd = self.theta0 + extra + kh * (self.h0 - h) - khd * hdot
        self.pitch(float(np.clip(cmd, self.theta0 - 10 * DEG, self.theta0 + 15 * DEG)))

    def coordinate(self) -> None:
        # rudder > 0 yaws left: null the sideslip (beta > 0 needs a yaw to the right); no yaw
        # damping on r, which would oppose the steady turn rate
        self.set("fcs/rudder-cmd-norm", -self.g.yaw * self.f["aero/beta-rad"])

    def heading(self) -> None:
        kpsi, kr = self.g.heading
        e = self.f["attitude/psi-rad"] - self.psi0
        e = (e + math.pi) % (2 * math.pi) - math.pi
        self.set("fcs/rudder-cmd-norm", kpsi * e + kr * self.f["velocities/r-rad_sec"])

    def throttle(self, offset: float, engines: range | None = None) -> None:
        for i in engines if engines is not None else range(len(self.thr)):
            self.f[f"fcs/throttle-cmd-norm[{i}]"] = float(np.clip(self.thr[i] + offset, 0, 1))

    def full_throttle(self) -> None:
        for i in range(len(self.thr)):
            self.f[f"fcs/throttle-cmd-norm[{i}]"] = 1.0


_REC = ("accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2",
        "accelerations/a-pilot-z-ft_sec2", "velocities/p-rad_sec", "velocities/q-rad_sec",
        "velocities/r-rad_sec", "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2",
        "accelerations/rdot-rad_sec2", "attitude/phi-rad", "attitude/theta-rad",
        "attitude/psi-rad")


def _initial(fdm: Any, ac: AircraftProfile, manoeuvre: str, p: dict[str, Any],
             speed_scale: float) -> None:
    """Set initial conditions, configuration and trim (raises on trim failure)."""
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    ground = manoeuvre in ("takeoff", "engine_failure")
    approach = manoeuvre in ("go_around", "landing")
    if ground:
        fdm["ic/h-agl-ft"] = 5.0
        fdm["ic/vc-kts"] = ac.takeoff_start_kts * speed_scale
        wind = p["headwind_kts"] * KT / FT
        fdm["ic/vw-north-fps"] = -wind  # heading north: a headwind blows towards the south
    elif approach:
        fdm["ic/h-agl-ft"] = p["start_agl_ft"]
        fdm["ic/vc-kts"] = ac.approach_kts * speed_scale
        fdm["ic/gamma-deg"] = -3.0
    else:
        c = ac.cruise if p.get("condition", "cruise") == "cruise" else ac.low
        fdm["ic/h-agl-ft"] = c.altitude_ft
        fdm["ic/vc-kts"] = c.speed_kts * speed_scale
        fdm["ic/gamma-deg"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["gear/gear-cmd-norm"] = 1.0 if (ground or approach) else 0.0
    fdm["fcs/flap-cmd-norm"] = (ac.takeoff_flaps if ground else
                                ac.approach_flaps if approach else 0.0)
    for _ in range(2):
        fdm.run()
    fdm["simulation/do_simple_trim"] = 2 if ground else 1
    if ground:
        # the gear settles for a moment after a ground trim (a ~2 g jolt in the first steps);
        # the recording starts once it has
        for _ in range(GROUND_SETTLE_STEPS):
            fdm.run()


def fly(ac: AircraftProfile, manoeuvre: str, p: dict[str, Any], seed: int, *, name: str,
        family: str) -> Scenario:
    """Fly one manoeuvre; ``p`` are drawn parameters (:func:`draw_params`), ``seed`` seeds
    JSBSim's turbulence and the trim retries. Returns a ``source = "jsbsim"`` scenario at the
    JSBSim step (1/120 s)."""
    import jsbsim

    rng = np.random.default_rng([seed, 7])
    with _in_temp_dir():
        fdm = None
        scale = 1.0
        for attempt in range(TRIM_ATTEMPTS):
            fdm = _new_fdm(ac.model)
            try:
                _initial(fdm, ac, manoeuvre, p, scale)
                break
            except (jsbsim.TrimFailureError, RuntimeError) as exc:
                if attempt == TRIM_ATTEMPTS - 1:
                    raise ScenarioError(
                        f"JSBSim trim failed for {ac.model} ({manoeuvre}, scenario {name!r}) "
                        f"after {TRIM_ATTEMPTS} initial conditions (speed scales up to "
                        f"{scale:.3f}): {exc}") from exc
                scale = 1.0 + float(rng.uniform(-0.03, 0.03))
        assert fdm is not None
        data = _script(fdm, ac, manoeuvre, p, seed)
    dt = 1.0 / 120.0
    n = data.shape[0]
    t = np.arange(n, dtype=np.float64) * dt
    att = data[:, 9:12].copy()
    att[:, 2] = np.unwrap(att[:, 2])
    att[:, 2] -= 2.0 * math.pi * round(att[0, 2] / (2.0 * math.pi))  # start in [-pi, pi]
    params = {"aircraft": ac.key, "model": ac.model, "class": ac.aircraft_class,
              "manoeuvre": manoeuvre, "seed": seed, "jsbsim": jsbsim_version(),
              "trim_speed_scale": scale, **p}
    return Scenario(name, family, "jsbsim", t, data[:, 0:3] * FT, data[:, 3:6], data[:, 6:9],
                    att, params)


def _script(fdm: Any, ac: AircraftProfile, m: str, p: dict[str, Any], seed: int) -> np.ndarray:
    """Run the scripted pilot for ``p['duration_s']`` and record :data:`_REC` each step."""
    dt = fdm.get_delta_t()
    n = int(round(p["duration_s"] / dt)) + 1
    get = fdm.get_property_value
    out = np.empty((n, len(_REC)))
    flight = _ScriptedFlight(fdm, ac, m, p)
    flight.start(seed)
    for k in range(n):
        out[k] = [get(key) for key in _REC]
        if k == n - 1:
            break
        flight.control(k * dt)
        fdm.run()
    return out


class _ScriptedFlight:
    """The scripted pilot's per-step control of one manoeuvre (``m``, parameters ``p``):
    :meth:`start` sets the flight up before the first step, :meth:`control` sets the controls
    at sim time ``t`` [s] before each step; the events of a takeoff or landing (rotation,
    engine failure, flare, touchdown) are remembered in ``state`` (times [s])."""

    def __init__(self, fdm: Any, ac: AircraftProfile, m: str, p: dict[str, Any]) -> None:
        self.fdm = fdm
        self.ac = ac
        self.m = m
        self.p = p
        self.pilot = _Pilot(fdm, ac)
        self.state: dict[str, Any] = {"rotating_at": None, "failed_at": None,
                                      "flare_at": None, "touchdown_at": None}
        self.vr = ac.vr_kts + p.get("vr_offset_kts", 0.0)

    def start(self, seed: int) -> None:
        """Turbulence on (seeded by ``seed``) for ``turbulence``; full throttle and brakes off
        for ``takeoff`` and ``engine_failure``."""
        fdm, m, p = self.fdm, self.m, self.p
        if m == "turbulence":
            fdm["atmosphere/randomseed"] = int(seed)
            fdm["atmosphere/turb-type"] = 3
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = (
                p["w20_kts"] * KT / FT)
            fdm["atmosphere/turbulence/milspec/severity"] = float(round(p["severity"]))
        if m in ("takeoff", "engine_failure"):
            self.pilot.full_throttle()
            for b in ("left", "right", "center"):
                with contextlib.suppress(Exception):
                    fdm[f"fcs/{b}-brake-cmd-norm"] = 0.0

    def control(self, t: float) -> None:
        """Set the controls for the step starting at sim time ``t`` [s] (nothing for an
        unknown manoeuvre)."""
        m = self.m
        if m in ("level", "turbulence"):
            self._wings_level()
        elif m == "turn":
            self._turn(t)
        elif m in ("takeoff", "engine_failure"):
            self._takeoff(t)
        elif m == "go_around":
            self._go_around(t)
        elif m == "landing":
            self._landing(t)

    def _wings_level(self) -> None:
        """Wings level at the trim altitude, coordinated (``level``, ``turbulence``)."""
        self.pilot.bank(0.0)
        self.pilot.hold_altitude()
        self.pilot.coordinate()

    def _turn(self, t: float) -> None:
        """Roll in at the entry time, hold the bank, roll out; altitude held."""
        p, pilot = self.p, self.pilot
        bank = p["direction"] * p["bank_deg"] * DEG
        rate = p["roll_rate_deg_s"] * DEG
        t_exit = p["entry_s"] + p["bank_deg"] / p["roll_rate_deg_s"] + p["hold_s"]
        phi = _ramp(t, p["entry_s"], rate, bank) - _ramp(t, t_exit, rate, bank)
        pilot.bank(phi)
        # extra pitch for the load factor 1/cos(phi) needed to hold altitude
        cur = self.fdm["attitude/phi-rad"]
        pilot.hold_altitude(extra=0.5 * pilot.theta0 * (1.0 / max(math.cos(cur), 0.3) - 1.0))
        pilot.coordinate()

    def _takeoff(self, t: float) -> None:
        """The takeoff roll and rotation at V_R; for ``engine_failure`` engine 0 fails at
        V_1 + ``fail_offset_kts`` and the heading is held again after ``reaction_s``."""
        fdm, ac, p, pilot, state = self.fdm, self.ac, self.p, self.pilot, self.state
        vc = fdm["velocities/vc-kts"]
        if state["rotating_at"] is None and vc >= self.vr:
            state["rotating_at"] = t
        if self.m == "engine_failure" and state["failed_at"] is None and \
                vc >= ac.v1_kts + p["fail_offset_kts"]:
            state["failed_at"] = t
            fdm["fcs/throttle-cmd-norm[0]"] = 0.0
            fdm["propulsion/engine[0]/set-running"] = 0
        pilot.bank(0.0)
        if state["failed_at"] is None or t >= state["failed_at"] + p["reaction_s"]:
            pilot.heading()
        if state["rotating_at"] is not None:
            tgt = ac.rotate_pitch_deg * DEG
            pilot.pitch(pilot.theta0 + _ramp(t, state["rotating_at"],
                                             ac.rotate_rate_deg_s * DEG, tgt - pilot.theta0))

    def _go_around(self, t: float) -> None:
        """Trim pitch until ``initiate_s``, then full throttle and a pitch-up ramp."""
        p, pilot = self.p, self.pilot
        pilot.bank(0.0)
        pilot.coordinate()
        if t < p["initiate_s"]:
            pilot.pitch(pilot.theta0)
        else:
            pilot.full_throttle()
            pilot.pitch(pilot.theta0 + _ramp(t, p["initiate_s"], 3.0 * DEG,
                                             p["pitch_up_deg"] * DEG))

    def _landing(self, t: float) -> None:
        """The approach at trim pitch, an exponential flare from ``flare_agl_ft``, and after
        touchdown power idle and the nose lowered."""
        fdm, p, pilot, state = self.fdm, self.p, self.pilot, self.state
        agl = fdm["position/h-agl-ft"] * FT
        hdot = fdm["velocities/h-dot-fps"] * FT
        wow = fdm["gear/wow"] > 0.5
        if state["flare_at"] is None and agl <= p["flare_agl_ft"] * FT:
            state["flare_at"] = t
            state["tau"] = max(agl / max(-hdot, 0.5), 1.0)
        if state["touchdown_at"] is None and wow:
            state["touchdown_at"] = t
        pilot.bank(0.0)
        pilot.coordinate()
        if state["flare_at"] is None:
            pilot.pitch(pilot.theta0)
        elif state["touchdown_at"] is None:
            # exponential flare: sink-rate command -h / tau, floored at 0.3 m/s (1 ft/s),
            # flown through pitch; power to idle in the last 10 ft
            hdot_cmd = -max(agl / state["tau"], 0.3)
            extra = float(np.clip(FLARE_GAIN * (hdot_cmd - hdot), -2 * DEG,
                                  p["flare_pitch_deg"] * DEG + 6 * DEG))
            pilot.pitch(pilot.theta0 + extra)
            if agl < 10 * FT:
                pilot.throttle(-1.0)
        else:
            pilot.throttle(-1.0)
            pilot.pitch(pilot.theta0 - _ramp(t, state["touchdown_at"], 1.5 * DEG,
                                             pilot.theta0 + 1.0 * DEG))
