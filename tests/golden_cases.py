"""Golden trajectories of the physics and the environments: the cases, how they are run, and
(run as a script) how ``tests/data/golden_trajectories.npz`` was made.

Provenance: the stored file was written by ``python tests/golden_cases.py`` on main 5ce6bad
(the measured main's physics, moved into ``envs/physics/``) before the compiled-step rewrite;
``tests/test_golden.py`` runs the same cases on the current code and compares. Regenerate only
for an intended change of the numbers, and say why in the commit.

Inputs are stored with the outputs, so a change of a scenario generator does not change the
test: five 2-second windows (the most active part) of ``steps``, ``sines``, ``dryden``, a JSBSim
manoeuvre and an OMCT scenario, amplified three times (so that the limiter, the guard and,
with the guard off, stroke violations and terminations all occur within 2 s) and rounded to
float32, written as scenario NPZ files and read by
an env through an ordinary scenario config (``recordings.files``).

Cases, each on both bases and both limit methods, guard on and off:

- ``vec/<case>``: the native vector env, 5 members (one per scenario at the first reset, then
  autoreset on seeded draws), random actions in [-1.3, 1.3] changing every agent step;
- ``single/<case>``: the single env on one scenario, likewise;
- ``core/<case>``: :class:`MotionCueingCore` on all five scenarios at once, with a parameter
  schedule (random actions around an aggressive setting, mapped to parameters every 10 sim
  steps), every 10th sim step of
  the time histories and the whole run's fidelity sums.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).parent / "data" / "golden_trajectories.npz"

SCENARIOS = ("steps-sway-s0", "sines-roll-s0", "dryden-moderate-s0", "transport_turn-s0",
             "omct-surge-k+3")
WINDOW = 200            # sim steps (2 s at dt = 0.01 s)
AMPLIFY = 3.0           # the windows' cues (minus upright 1 g) x 3: limiter and guard act in 2 s
AGENT_STEPS = 24        # > WINDOW / substeps: every member truncates and autoresets
CORE_EVERY = 10         # sim steps per parameter change / stored sample of the core cases

# The golden trajectories were recorded on main 5ce6bad, before the exact translational
# scheme existed: every case pins the seed's scheme it was recorded with.
_SEED = {"translational_scheme": "seed"}
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "spms_exact_guard": ("env/spms.yaml", {"limit_method": "exact", "stroke_guard": True,
                                           **_SEED}),
    "spms_exact_noguard": ("env/spms.yaml", {"limit_method": "exact", "stroke_guard": False,
                                             **_SEED}),
    "spms_seed_guard": ("env/spms.yaml", {"limit_method": "seed", "stroke_guard": True,
                                          **_SEED}),
    "spms_seed_noguard": ("env/spms.yaml", {"limit_method": "seed", "stroke_guard": False,
                                            **_SEED}),
    "fsaa_guard": ("env/fsaa.yaml", {"stroke_guard": True, **_SEED}),
    "fsaa_noguard": ("env/fsaa.yaml", {"stroke_guard": False, **_SEED}),
}
SINGLE = {"spms_exact_guard": "dryden-moderate-s0", "spms_seed_noguard": "transport_turn-s0",
          "fsaa_guard": "steps-sway-s0"}
CORE = ("spms_exact_guard", "spms_seed_noguard", "fsaa_noguard")


def _active_window(f: np.ndarray, w: np.ndarray, g: float) -> int:
    """Start of the WINDOW-sample stretch with the most cue activity (threshold-scaled)."""
    u = np.concatenate([(f + [0.0, 0.0, g]) / 0.17, w / 0.0035], axis=1)
    energy = np.cumsum(np.concatenate([[0.0], (u * u).sum(axis=1)]))
    score = energy[WINDOW:] - energy[:-WINDOW]
    return int(np.argmax(score))


STRESS_ALLOWANCES = {"median_specific_force_g": [0.0, 10.0], "peak_specific_force_g": 20.0,
                     "peak_rate_rad_s": 30.0, "rms_rate_rad_s": 10.0, "mean_fz_g": 10.0}
"""The windows are amplified beyond a flight's plausibility on purpose (a stress test of the
physics): the scenario checks' explicit allowances for them."""


def make_inputs(dt: float = 0.01) -> dict[str, np.ndarray]:
    """The five input windows from the shipped library, amplified (:data:`AMPLIFY`): ``f``
    ``(5, WINDOW, 3)`` [m/s², body axes, gravity included], ``w`` ``(5, WINDOW, 3)`` [rad/s],
    float32-rounded."""
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.envs.util.units import G0

    lib = ScenarioLibrary.from_config()
    fs, ws = [], []
    for n in SCENARIOS:
        sc = lib.get(n).resample(dt)
        f, w = np.asarray(sc.specific_force), np.asarray(sc.angular_rate)
        k = _active_window(f, w, G0)
        up = np.array([0.0, 0.0, -G0])
        fs.append(up + AMPLIFY * (f[k:k + WINDOW] - up))
        ws.append(AMPLIFY * w[k:k + WINDOW])
    return {"f": np.array(fs, dtype=np.float32), "w": np.array(ws, dtype=np.float32)}


def write_scenario_config(folder: Path, f: np.ndarray, w: np.ndarray, dt: float = 0.01) -> Path:
    """Scenario NPZ files of the windows and a scenario config naming them; returns its path."""
    from washout_gym.envs.scenarios.record import Scenario

    lines = ["name: golden", "description: golden-trajectory inputs", "library_seed: 0",
             "synthetic_dt_s: 0.01", "recordings:", "  min_duration_s: 1.0", "  files:"]
    for i, n in enumerate(SCENARIOS):
        t = np.arange(f.shape[1], dtype=np.float64) * dt
        sc = Scenario(n, "golden", "file", t, f[i].astype(np.float64), w[i].astype(np.float64),
                      params={"plausibility": STRESS_ALLOWANCES})
        sc.to_npz(folder / f"{n}.npz")
        lines.append(f"    - {{path: {n}.npz, name: {n}, split: train}}")
    lines += ["aircraft: {}", "families: {}"]
    path = folder / "golden_scenarios.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _overrides(case: str, scenario_config: Path, names: list[str]) -> tuple[str, dict]:
    config, sim = CASES[case]
    return config, {"sim": sim, "scenarios": {"config": str(scenario_config), "names": names}}


def _infos(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    keys = sorted(k for k, v in rows[0].items() if isinstance(v, (float, int, np.ndarray))
                  and np.asarray(v).dtype.kind in "fiub")
    return {f"info.{k}": np.array([np.asarray(r[k]) for r in rows]) for k in keys}


def run_vector(case: str, scenario_config: Path) -> dict[str, np.ndarray]:
    """The vector env on all five scenarios, random actions every agent step."""
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    config, kw = _overrides(case, scenario_config, list(SCENARIOS))
    n = len(SCENARIOS)
    env = WashoutTuningVectorEnv(num_envs=n, config=config, **kw)
    obs, _ = env.reset(seed=7, options={"scenario": list(SCENARIOS)})
    rng = np.random.default_rng(2024)
    out: dict[str, list] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    rows = []
    for _ in range(AGENT_STEPS):
        a = rng.uniform(-1.3, 1.3, (n, env.single_action_space.shape[0])).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["reward"].append(r)
        out["terminated"].append(term)
        out["truncated"].append(trunc)
        rows.append(info)
    return {**{k: np.array(v) for k, v in out.items()}, **_infos(rows)}


def run_single(case: str, scenario_config: Path) -> dict[str, np.ndarray]:
    """The single env on one scenario, random actions every agent step, reset at episode end."""
    from washout_gym.envs.washout_env import WashoutTuningEnv

    name = SINGLE[case]
    config, kw = _overrides(case, scenario_config, [name])
    env = WashoutTuningEnv(config, **kw)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(99)
    out: dict[str, list] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    rows = []
    for _ in range(AGENT_STEPS):
        a = rng.uniform(-1.3, 1.3, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["reward"].append(r)
        out["terminated"].append(term)
        out["truncated"].append(trunc)
        rows.append(info)
        if term or trunc:
            out["obs"].append(env.reset()[0])
    return {**{k: np.array(v) for k, v in out.items()}, **_infos(rows)}


def core_schedule(case: str, scenario_config: Path) -> np.ndarray:
    """``(5, WINDOW // CORE_EVERY, P)`` washout parameters of the core cases: seeded random
    actions through the env config's action mapping."""
    from washout_gym.envs.config import load_env_config

    config, kw = _overrides(case, scenario_config, list(SCENARIOS))
    cfg = load_env_config(config, **kw)
    rng = np.random.default_rng(11)
    n, m = len(SCENARIOS), WINDOW // CORE_EVERY
    # around an aggressive setting (gains up, break frequencies down), so the guard acts
    bias = np.array([-0.6 if p.name.startswith("omega") else 0.6 for p in cfg.action])
    a = np.clip(bias + rng.uniform(-0.7, 0.7, (n * m, len(cfg.action))), -1.0, 1.0)
    from washout_gym.envs.action import action_to_params

    # the env config's action mapping (envs/action.py; on 5ce6bad a method of EnvConfig)
    return action_to_params(cfg, a).reshape(n, m, -1)


def run_core(case: str, scenario_config: Path, f: np.ndarray, w: np.ndarray,
             schedule: np.ndarray) -> dict[str, np.ndarray]:
    """The core stepped sim step by sim step with the parameters of ``schedule``."""
    from washout_gym.envs.config import load_env_config
    from washout_gym.envs.physics.core import MotionCueingCore
    from washout_gym.envs.physics.metrics import FidelityAccumulator

    config, kw = _overrides(case, scenario_config, list(SCENARIOS))
    cfg = load_env_config(config, **kw)
    n = f.shape[0]
    core = MotionCueingCore(n, cfg.sim, cfg.reference)
    core.reset()
    acc = FidelityAccumulator(n, core.thresholds)
    keep: dict[str, list] = {k: [] for k in ("pose", "velocity", "legs", "f_sim", "omega_sim",
                                             "perceived_ac", "perceived_sim", "margins",
                                             "limits_neg", "limits_pos", "command")}
    flags: dict[str, list] = {"envelope_hit": [], "guard": [], "violation": []}
    f64, w64 = f.astype(np.float64), w.astype(np.float64)
    for k in range(f.shape[1]):
        if k % CORE_EVERY == 0:
            core.set_params(schedule[:, k // CORE_EVERY])
        s = core.step(f64[:, k], w64[:, k])
        b = s.base
        acc.update(s.perceived_ac, s.perceived_sim, b.envelope_hit, b.guard, b.violation,
                   b.margins.min(axis=1))
        for key in flags:
            flags[key].append(np.array(getattr(b, key)))
        if k % CORE_EVERY == CORE_EVERY - 1:
            for key in ("pose", "velocity", "legs", "margins", "limits_neg", "limits_pos"):
                keep[key].append(np.array(getattr(b, key)))
            for key in ("f_sim", "omega_sim", "perceived_ac", "perceived_sim", "command"):
                keep[key].append(np.array(getattr(s, key)))
    m = acc.summary()
    out = {k: np.array(v) for k, v in keep.items()}
    out.update({k: np.array(v) for k, v in flags.items()})
    out.update({f"metrics.{k}": np.asarray(getattr(m, k)) for k in m.__dataclass_fields__})
    return out


def run_all(folder: Path, f: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
    """Every case, keyed ``<kind>/<case>/<array>``."""
    cfg_path = write_scenario_config(folder, f, w)
    out: dict[str, np.ndarray] = {}
    for case in CASES:
        for k, v in run_vector(case, cfg_path).items():
            out[f"vec/{case}/{k}"] = v
    for case in SINGLE:
        for k, v in run_single(case, cfg_path).items():
            out[f"single/{case}/{k}"] = v
    for case in CORE:
        schedule = core_schedule(case, cfg_path)
        out[f"core/{case}/schedule"] = schedule
        for k, v in run_core(case, cfg_path, f, w, schedule).items():
            out[f"core/{case}/{k}"] = v
    return out


def main() -> None:
    """Write :data:`DATA` (inputs from the shipped library, outputs from the current code)."""
    import tempfile

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--keep-inputs", action="store_true",
                   help="reuse the stored input windows instead of cutting them afresh")
    args = p.parse_args()
    if args.keep_inputs:
        with np.load(DATA) as z:
            inputs = {"f": z["input/f"], "w": z["input/w"]}
    else:
        inputs = make_inputs()
    with tempfile.TemporaryDirectory() as tmp:
        out = run_all(Path(tmp), inputs["f"], inputs["w"])
    out["input/f"], out["input/w"] = inputs["f"], inputs["w"]
    for k, v in list(out.items()):
        if v.dtype.kind in "iu":     # counts and flags: the smallest integer type that holds them
            out[k] = v.astype(np.int32)
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **out)
    print(f"wrote {DATA} ({DATA.stat().st_size / 1024:.0f} kB, {len(out)} arrays)")


if __name__ == "__main__":
    main()
