"""The per-scenario oracle: a bound on every scenario, its content-keyed cache, its agent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from washout_gym.agents import load_agent
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.tuning.oracle import (
    OracleConfig,
    build_oracle,
    code_digest,
    env_digest,
    stale_scenarios,
)

SCEN = ["steps-roll-s1", "omct-heave-k+2"]
SPEC = EnvSpec("env/spms.yaml", {"max_episode_steps": 40})
TINY = OracleConfig(budget=9, population=4)


def test_oracle_bounds_caches_and_acts(tmp_path: Path) -> None:
    out = tmp_path / "oracle.json"
    res = build_oracle(SPEC, SCEN, out, TINY, progress=False)
    assert sorted(res.tuned) == sorted(SCEN) and not res.reused
    data = json.loads(out.read_text())
    assert data["kind"] == "oracle" and "UPPER BOUND" in data["note"]
    for n in SCEN:
        e = data["scenarios"][n]
        assert e["perceived_error_rms"] <= e["reference_perceived_error_rms"]
        assert len(e["action"]) == len(data["action_names"])
    # the same request again: everything from the file, nothing tuned
    again = build_oracle(SPEC, SCEN, out, TINY, progress=False)
    assert not again.tuned and sorted(again.reused) == sorted(SCEN)
    # another file can serve as a cache; a new scenario is tuned alone
    more = build_oracle(SPEC, [*SCEN, "pulses-yaw-s1"], tmp_path / "b.json", TINY,
                        caches=[out], progress=False)
    assert more.tuned == ["pulses-yaw-s1"]
    # another env (horizon) makes every entry stale
    other = SPEC.build(max_episode_steps=41)
    assert env_digest(other) != env_digest(SPEC.build())
    assert sorted(stale_scenarios(data, other, SCEN)) == sorted(SCEN)
    assert stale_scenarios(data, SPEC.build(), SCEN) == []
    assert env_digest(SPEC.build(static=True)) == env_digest(SPEC.build())
    assert len(code_digest()) == 64
    # the agent acts per scenario, and only once told which
    agent = load_agent(f"oracle:{out}")
    agent.bind(SPEC.build())
    with pytest.raises(RuntimeError, match="set_scenarios"):
        agent.predict(np.zeros((2, 5)))
    agent.set_scenarios(SCEN[::-1])
    a, _ = agent.predict(np.zeros((2, 5)))
    np.testing.assert_allclose(a[0], data["scenarios"][SCEN[1]]["action"], rtol=1e-6)
    with pytest.raises(CheckpointError, match="no vector for scenario"):
        agent.set_scenarios(["steps-yaw-s0"])


def test_oracle_is_not_a_static_vector(tmp_path: Path) -> None:
    out = tmp_path / "oracle.json"
    build_oracle(SPEC, SCEN[:1], out, TINY, progress=False)
    with pytest.raises(CheckpointError, match="not a static agent"):
        load_agent(f"tuned:{out}")


def test_oracle_never_worse_than_its_start(tmp_path: Path) -> None:
    from washout_gym.train.tuning.static import StaticScorer

    cfg = SPEC.build(static=True)
    start = np.linspace(-0.6, 0.6, len(cfg.action))
    tuner = OracleConfig(budget=6, population=4, starts=(tuple(start),))
    out = tmp_path / "o.json"
    build_oracle(SPEC, SCEN, out, tuner, progress=False)
    data = json.loads(out.read_text())
    err = StaticScorer(cfg, SCEN)(np.repeat(start[None], len(SCEN), axis=0))
    for n, e in zip(SCEN, err["perceived_error_rms"]):
        assert data["scenarios"][n]["perceived_error_rms"] <= e
    # the start is part of the key: another start makes the entries stale
    assert stale_scenarios(data, SPEC.build(), SCEN) == []
    data["tuner_settings"]["starts"] = [[0.0] * len(cfg.action)]
    assert sorted(stale_scenarios(data, SPEC.build(), SCEN)) == sorted(SCEN)


def test_tune_oracle_command(tmp_path: Path, capsys) -> None:
    from washout_gym.train.commands.cli import main

    out = tmp_path / "o.json"
    args = ["tune", "--oracle", "heldout", "--scenarios", "steps-roll-s1", "--budget", "5",
            "--population", "4", "--output", str(out), "--no-progress"]
    assert main(args) == 0
    assert "1 scenarios tuned" in capsys.readouterr().out
    assert main(args) == 0
    assert "0 scenarios tuned" in capsys.readouterr().out
    assert list(json.loads(out.read_text())["scenarios"]) == ["steps-roll-s1"]


def test_cache_keys_do_not_depend_on_the_last_bit() -> None:
    """Another CPU's exp/log/sin may differ in the last bit: a key made of such values is
    the same when they differ by an ulp, and a generated scenario is keyed by its recipe, not
    by the bytes its generator computed on this machine."""
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.tuning.oracle import _sha, scenario_identity

    x = 0.1 + 0.2
    assert _sha({"a": x, "b": [np.float64(x)]}) == _sha({"a": np.nextafter(x, 1.0),
                                                          "b": [np.nextafter(x, 0.0)]})
    assert _sha({"a": x}) != _sha({"a": x * (1 + 1e-9)})
    lib = ScenarioLibrary.from_config("pkg:scenarios.yaml")
    sc = lib.get("dryden-moderate-s0")
    ulp = sc.replace(specific_force=np.nextafter(sc.specific_force, np.inf))
    assert scenario_identity(ulp) == scenario_identity(sc) and ulp.digest() != sc.digest()
    rec = sc.replace(source="file")
    assert scenario_identity(rec.replace(specific_force=rec.specific_force * 1.001)) != \
        scenario_identity(rec)
