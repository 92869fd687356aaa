"""``washout-gym experiment`` (anchors only, tiny budgets): one command writes the report and
the agents it evaluated, and agents.txt re-evaluates them."""

from __future__ import annotations

import csv
from pathlib import Path

import yaml

from washout_gym.train.commands.cli import main

SCEN = ["steps-pitch-s1", "omct-sway-k+1"]


def test_experiment_anchors_and_agents_txt(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tune.yaml").write_text(yaml.safe_dump({
        "env": {"config": "env/spms_static.yaml",
                "overrides": {"scenarios": {"names": ["steps-pitch-s0"]},
                              "max_episode_steps": 20}},
        "budget": 3, "population": 2, "output": "unused"}))
    args = ["experiment", "--tune-config", "tune.yaml", "--runs", "runs", "--output", "res",
            "--scenarios", *SCEN, "--oracle-budget", "5", "--no-progress", "--no-plots"]
    assert main(args) == 0
    specs = (tmp_path / "res" / "agents.txt").read_text().split()
    assert specs == ["still", "reference", "tuned=tuned:res/agents/tuned.json",
                     "oracle=oracle:res/agents/oracle.json"]
    rows = list(csv.DictReader((tmp_path / "res" / "results.csv").open()))
    assert {r["agent"] for r in rows} == {"still", "reference", "tuned", "oracle"}
    assert len(rows) == 4 * len(SCEN)
    assert (tmp_path / "res" / "report.md").is_file()
    # the committed list re-evaluates the same agents
    assert main(["evaluate", "--agents", *specs, "--scenarios", *SCEN, "--output", "again",
                 "--no-progress", "--no-plots"]) == 0
    again = {(r["agent"], r["scenario"]): r["perceived_error_rms"]
             for r in csv.DictReader((tmp_path / "again" / "results.csv").open())}
    assert again == {(r["agent"], r["scenario"]): r["perceived_error_rms"] for r in rows}
