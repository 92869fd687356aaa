"""Model-predictive cueing (agents/mpc.py; docs/physics.md §9.5): the prediction model against
the plant, constraints on aggressive scenarios, determinism, a surge step against the
reference, causality, the settings file, and the agents in the evaluation and its report."""

from __future__ import annotations

import numpy as np
import pytest

from washout_gym.agents import load_agent, parse_agent_spec
from washout_gym.agents.mpc import _NZ, CueingModel, MPCAgent, MPCSettings
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.washout_env import WashoutTuningEnv
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.evaluation import report
from washout_gym.train.evaluation.evaluation import agent_env_config, evaluate, run_batch

SPEC = EnvSpec("env/spms.yaml", {"max_episode_steps": 80})
AGGRESSIVE = ["fighter-go_around-s0", "fighter-turn-s0", "steps-heave-s1"]


def _run(spec: str, names: list[str], env: EnvSpec = SPEC):
    agent = load_agent(spec)
    run = run_batch(agent, agent_env_config(agent, env, names), names)
    return agent, run


def test_prediction_model_matches_the_plant_over_a_decision() -> None:
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]},
                           motion_command={"mode": "direct"})
    env.reset(seed=0, options={"scenario": "steps-surge-s0"})
    rng = np.random.default_rng(0)
    for _ in range(8):                                # leave neutral, with a pose and rates
        env.step(rng.uniform(-0.3, 0.3, 6).astype(np.float32))
    b = env.batch
    model = CueingModel(b)
    r = b.core.state[0]
    base = r["base"]
    z = np.zeros(_NZ)
    z[0:6], z[6:12], z[12:18] = base["pose"], base["velocity"], base["command"]
    z[18:27] = r["perception_sim"]["oto_xu"].T.ravel()
    z[27:39] = r["perception_sim"]["can_xu"].T.ravel()
    z[39] = 1.0
    A, B, C = model.cab_model(np.asarray(base["pose"]), np.asarray(base["rotation"]))
    a = rng.uniform(-0.3, 0.3, 6).astype(np.float32)
    u = a.astype(np.float64) * model.a_l
    for _ in range(b.substeps):
        z = A @ z + B @ u
    y = C @ z
    env.step(a)
    assert np.allclose(y[6:12], b.core.base.pose[0], rtol=0, atol=1e-9)      # pose: exact
    assert np.allclose(y[12:18], b.core.base.command[0], rtol=0, atol=1e-9)
    sim = b.last_perceived_sim[0]
    # perceived cue: linearised about the start pose, within 1 % of the threshold
    assert np.all(np.abs(y[:6] - sim) <= 0.01 * b.core.thresholds)


@pytest.mark.parametrize("kind", ["mpc_preview", "mpc"])
def test_constraints_hold_on_aggressive_scenarios(kind: str) -> None:
    agent, run = _run(kind, AGGRESSIVE)
    for r in run.rows:
        assert r["stroke_violations"] == 0 and r["min_margin"] >= 0.0
        assert r["guard_activations"] == 0          # the plan itself keeps off the stroke
    stats = agent.solve_stats()
    assert stats["decisions"] == 80 * len(AGGRESSIVE) and stats["fallbacks"] == 0
    assert stats["solve_mean_s"] > 0 and stats["real_time_factor"] > 0


def test_deterministic() -> None:
    _, a = _run("mpc_preview", ["fighter-turn-s0"])
    _, b = _run("mpc_preview", ["fighter-turn-s0"])
    assert a.rows[0]["perceived_error_rms"] == b.rows[0]["perceived_error_rms"]
    assert np.array_equal(a.motion[0], b.motion[0])


def test_surge_step_perceived_error_below_the_reference() -> None:
    spec = EnvSpec("env/spms.yaml")
    errs = {k: _run(k, ["steps-surge-s0"], spec)[1].rows[0]["perceived_error_rms"]
            for k in ("reference", "mpc", "mpc_preview")}
    assert errs["mpc"] < 0.8 * errs["reference"]
    assert errs["mpc_preview"] < 0.2 * errs["reference"]
    assert errs["mpc_preview"] < errs["mpc"]


def test_causal_mpc_never_reads_the_future() -> None:
    causal = MPCAgent()
    preview = MPCAgent(preview=True)
    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]},
                           motion_command={"mode": "direct"})
    env.reset(seed=0, options={"scenario": "steps-surge-s0"})
    for a in (causal, preview):
        a.attach(env.batch)
    data = np.zeros((40, 6))
    data[:, 2] = -9.80665
    data[11:] = np.nan                                 # the future (row 10 is "now")
    w = causal._aircraft_cue(data, 0, 10, 40, 30)
    assert np.isfinite(w).all()
    assert np.isnan(preview._aircraft_cue(data, 0, 10, 40, 30)).any()


def test_settings_file_and_specs(tmp_path) -> None:
    assert parse_agent_spec("mpc") == ("mpc", "mpc", None)
    assert parse_agent_spec("fast=mpc_preview:x.yaml") == ("fast", "mpc_preview", "x.yaml")
    p = tmp_path / "mpc.yaml"
    MPCAgent(settings=MPCSettings(horizon_s=2.0, prediction="hold")).save(p)
    a = load_agent(f"mpc:{p}")
    assert isinstance(a, MPCAgent) and a.settings.horizon_s == 2.0
    assert a.settings.prediction == "hold"
    b = load_agent(f"mpc_preview:{p}")
    assert b.settings.prediction == "preview" and b.kind == "mpc_preview"
    p.write_text("horizon: 2\n")
    with pytest.raises(ConfigError, match="unknown key"):
        load_agent(f"mpc:{p}")
    p.write_text("prediction: preview\n")
    with pytest.raises(ConfigError, match="mpc_preview"):
        load_agent(f"mpc:{p}")


def test_evaluation_rows_replay_and_upper_bound_label(tmp_path) -> None:
    res = evaluate(["reference", "mpc", "mpc_preview"],
                   scenarios=["steps-surge-s1", "omct-pitch-k+0"], env_config=SPEC,
                   plots=False, progress=False, output=tmp_path)
    assert not [n for n in res.notes if "replay" in n]  # replays equal the env's episodes
    assert sum("QP solve (OSQP) per decision" in n for n in res.notes) == 2
    roles = {a.name: a.role for a in res.agents}
    assert roles == {"reference": "reference", "mpc": "mpc", "mpc_preview": "mpc_preview"}
    assert {r["agent"] for r in res.omct} == {"reference", "mpc", "mpc_preview"}
    report.write(res, tmp_path, plots=False)
    text = (tmp_path / "report.md").read_text()
    assert "UPPER BOUND: model-predictive cueing" in text


def test_missing_settings_file_names_what_it_should_be(tmp_path) -> None:
    from washout_gym.train.common.prerequisites import MissingPrerequisite, require_agent_files

    require_agent_files(["mpc", "mpc_preview"])           # no path: the defaults
    with pytest.raises(MissingPrerequisite, match="MPC settings YAML"):
        require_agent_files([f"mpc:{tmp_path / 'nope.yaml'}"])
