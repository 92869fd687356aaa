"""Issue 17, class 1: provenance that could be sidestepped. An attacker edits an agent file's
``env.files`` (empties it, drops a role) or changes a bank / shadow set that a local env config
names; every variant is refused when the agent is loaded, naming what is wrong."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml

from washout_gym.agents import StaticAgent, load_agent
from washout_gym.envs.config import config_root
from washout_gym.envs.util.errors import CheckpointError


def _local_env(folder: Path, bank: bool = True, shadow: bool = True) -> Path:
    """A local env config (a copy of the shipped one) naming a local bank and shadow set."""
    root = config_root()
    data = yaml.safe_load((root / "env" / "spms.yaml").read_text(encoding="utf-8"))
    data["reference"] = "pkg:washout/reference_spms.yaml"
    data["sim"] = {**data["sim"], "spms": "pkg:spms.yaml", "fsaa": "pkg:fsaa.yaml",
                   "perception": "pkg:perception.yaml"}
    data["scenarios"] = {**data.get("scenarios", {}), "config": "pkg:scenarios.yaml"}
    if bank:
        shutil.copy(root / "washout" / "bank_channel_band.json", folder / "bank.json")
        data["action_bank"] = {"file": "bank.json", "temperature": 8.0, "default": "all"}
    if shadow:
        shutil.copy(root / "washout" / "reference_spms.yaml", folder / "shadow.yaml")
        data["reward"] = {**data["reward"], "mode": "shadow_log_ratio",
                          "shadow_params": "shadow.yaml"}
    path = folder / "env.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def _edit(path: Path, fn) -> None:
    data = json.loads(path.read_text(encoding="utf-8"))
    fn(data)
    path.write_text(json.dumps(data), encoding="utf-8")


def _spms_names() -> tuple[str, ...]:
    from washout_gym.envs.config import load_env_config

    return tuple(p.name for p in load_env_config("pkg:env/spms.yaml").action)


@pytest.fixture()
def shipped_agent(tmp_path: Path) -> Path:
    names = _spms_names()
    return StaticAgent([0.0] * len(names), names, name="t",
                       env_spec={"config": "pkg:env/spms.yaml", "overrides": {}}
                       ).save(tmp_path / "best.json")


def test_provenance_empty_files_is_refused(shipped_agent: Path) -> None:
    _edit(shipped_agent, lambda d: d["env"].__setitem__("files", {}))
    with pytest.raises(CheckpointError, match=r"records no hash for \['config', 'reference'"):
        load_agent(f"tuned:{shipped_agent}")


def test_provenance_partial_files_is_refused(shipped_agent: Path) -> None:
    _edit(shipped_agent, lambda d: d["env"]["files"].pop("reference"))
    with pytest.raises(CheckpointError, match=r"records no hash for \['reference'\]"):
        load_agent(f"tuned:{shipped_agent}")


def test_provenance_substituted_reference_behind_partial_files_is_refused(
        tmp_path: Path) -> None:
    # the attack of the issue: a local reference drive swapped in, its role dropped from files
    ref = tmp_path / "ref.yaml"
    shutil.copy(config_root() / "washout" / "reference_spms.yaml", ref)
    names = _spms_names()
    agent = StaticAgent([0.0] * len(names), names, name="t",
                        env_spec={"config": "pkg:env/spms.yaml",
                                  "overrides": {"reference": str(ref)}})
    path = agent.save(tmp_path / "best.json")
    assert load_agent(f"tuned:{path}").env_spec is not None  # intact: loads
    ref.write_text(ref.read_text(encoding="utf-8").replace("gain_x: ", "gain_x: 0.9 #"),
                   encoding="utf-8")
    _edit(path, lambda d: d["env"]["files"].pop("reference"))
    with pytest.raises(CheckpointError, match="records no hash for"):
        load_agent(f"tuned:{path}")


def test_provenance_trust_still_accepts_an_unhashed_spec(shipped_agent: Path) -> None:
    _edit(shipped_agent, lambda d: d["env"].__setitem__("files", {}))
    assert load_agent(f"tuned:{shipped_agent}", trust_checkpoint=True).env_spec is not None


def test_provenance_bank_named_in_a_local_env_config_is_hashed(tmp_path: Path) -> None:
    env = _local_env(tmp_path)
    names = tuple(json.loads((tmp_path / "bank.json").read_text())["action_names"])
    agent = StaticAgent([0.0] * len(names), names, name="t",
                        env_spec={"config": str(env), "overrides": {}})
    path = agent.save(tmp_path / "best.json")
    files = json.loads(path.read_text())["env"]["files"]
    assert {"action_bank.file", "reward.shadow_params"} <= set(files)
    load_agent(f"tuned:{path}")  # intact: loads
    bank = json.loads((tmp_path / "bank.json").read_text())
    bank["vectors"][0]["action"] = [0.5 * x for x in bank["vectors"][0]["action"]]
    (tmp_path / "bank.json").write_text(json.dumps(bank))
    with pytest.raises(CheckpointError, match="'action_bank.file'.*changed or substituted"):
        load_agent(f"tuned:{path}")


def test_provenance_shadow_set_named_in_a_local_env_config_is_hashed(tmp_path: Path) -> None:
    env = _local_env(tmp_path, bank=False)
    names = _spms_names()
    path = StaticAgent([0.0] * len(names), names, name="t",
                       env_spec={"config": str(env), "overrides": {}}
                       ).save(tmp_path / "best.json")
    load_agent(f"tuned:{path}")
    shadow = tmp_path / "shadow.yaml"
    shadow.write_text(shadow.read_text(encoding="utf-8") + "\n# changed\n", encoding="utf-8")
    with pytest.raises(CheckpointError, match="'reward.shadow_params'.*changed or substituted"):
        load_agent(f"tuned:{path}")
