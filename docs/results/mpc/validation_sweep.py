"""The causal MPC's cue prediction, compared on validation scenarios (docs/results/mpc/README.md).

Runs the reference, the tuned vector and the causal ``mpc`` with each prediction of
``configs/mpc/`` (and the default, decay 1 s) on seven validation scenarios of different
families, the first 30 s of each, and writes ``validation_sweep.csv`` beside this file: per
agent, the mean log-ratio of its perceived-error RMS to the reference's, and each scenario's
error. Validation scenarios only: nothing held out is used to choose the prediction.

    .venv/bin/python docs/results/mpc/validation_sweep.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from washout_gym.agents import load_agent
from washout_gym.envs.util.io import atomic_write_text
from washout_gym.train.evaluation.evaluation import agent_env_config, run_batch
from washout_gym.train.common.run_config import EnvSpec

NAMES = ["attack_a4-go_around-s2", "dryden-light-s2", "heavy_b747-go_around-s2",
         "light_c182-turbulence-s2", "transport_turn-s2", "trijet_md11-go_around-s2",
         "pulses-heave-s1"]
AGENTS = ["reference", "tuned:docs/results/agents/tuned.json",
          "mpc_decay0.5=mpc:configs/mpc/decay_0.5s.yaml", "mpc",
          "mpc_decay3=mpc:configs/mpc/decay_3s.yaml", "mpc_hold=mpc:configs/mpc/hold.yaml"]


def main() -> None:
    """Run the sweep and write the CSV."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    lib = ScenarioLibrary.from_config()
    assert all(n in lib.names("validation") for n in NAMES)
    spec = EnvSpec("env/spms.yaml", {"max_episode_steps": 300})
    errors: dict[str, dict[str, float]] = {}
    lines = ["agent,mean_log_ratio,change_pct," + ",".join(NAMES)]
    for s in AGENTS:
        agent = load_agent(s)
        run = run_batch(agent, agent_env_config(agent, spec, NAMES), NAMES)
        errors[agent.name] = {r["scenario"]: r["perceived_error_rms"] for r in run.rows}
        ref = errors["reference"]
        lr = float(np.mean([math.log(errors[agent.name][n] / ref[n]) for n in NAMES]))
        row = f"{agent.name},{lr:.4f},{100 * (math.exp(lr) - 1):+.1f}," + \
            ",".join(f"{errors[agent.name][n]:.4f}" for n in NAMES)
        print(row, flush=True)
        lines.append(row)
    atomic_write_text(Path(__file__).with_name("validation_sweep.csv"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
