"""Configuration as validated data, the findings of issues 11 and 12 on it: optional keys with
defaults, configs that compare and hash, overrides applied to a config object, one merge, one
SPLITS, one reader accessor, bounded YAML (alias bombs, nesting, duplicate keys), messages that
quote short, and one import direction between the record and the recording format."""

from __future__ import annotations

import ast
import time
from pathlib import Path

import pytest
import yaml

from washout_gym.envs.config import (
    SPLITS,
    config_root,
    load_env_config,
    load_fsaa,
    load_perception,
    load_spms,
    load_washout,
)
from washout_gym.envs.config.env import merge_overrides
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.reading import ReadLimits, current_limits, read_limits

REPO = Path(__file__).resolve().parents[1]


def _shipped(name: str) -> dict:
    return yaml.safe_load((config_root() / name).read_text(encoding="utf-8"))


@pytest.mark.parametrize("name, loader", [
    ("spms.yaml", load_spms), ("fsaa.yaml", load_fsaa), ("perception.yaml", load_perception),
    ("washout/reference_spms.yaml", load_washout), ("env/spms.yaml", load_env_config)])
def test_omitted_optional_description_takes_its_default(tmp_path: Path, name: str,
                                                        loader) -> None:
    data = _shipped(name)
    data.pop("description")
    p = tmp_path / "x.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    loader(p)  # used to fail: "value '' is not allowed; expected a non-empty string"


def test_library_description_optional(tmp_path: Path) -> None:
    from washout_gym.envs.scenarios import ScenarioLibrary

    data = _shipped("scenarios.yaml")
    data.pop("description")
    for fam in data["families"].values():
        fam.pop("description", None)
    data["recordings"]["files"] = []
    p = tmp_path / "lib.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    assert len(ScenarioLibrary.from_config(p)) > 100


def test_configs_compare_and_hash() -> None:
    a, b = load_env_config(), load_env_config()
    assert a == b and hash(a) == hash(b)
    assert a.sim.spms.geometry == b.sim.spms.geometry
    assert len({a, b, load_env_config(max_episode_steps=3)}) == 2
    assert not a.sim.spms.geometry.upper.flags.writeable


def test_overrides_apply_to_a_config_object() -> None:
    base = load_env_config("env/spms.yaml", max_episode_steps=7)
    more = load_env_config(base, reward={"envelope_hit": 0.5})
    assert more.max_episode_steps == 7 and more.reward.envelope_hit == 0.5
    assert more.reward.guard_activation == base.reward.guard_activation  # merged, not replaced
    again = load_env_config(more, sim={"stroke_guard": False})
    assert again.max_episode_steps == 7 and not again.sim.stroke_guard
    assert "max_episode_steps" in again.source and "sim" in again.source


def test_one_merge_one_splits() -> None:
    assert merge_overrides({"sim": {"dt": 0.01, "base": "spms"}, "x": 1},
                           {"sim": {"dt": 0.02}, "x": 2}) == {"sim": {"dt": 0.02,
                                                                      "base": "spms"}, "x": 2}
    from washout_gym.envs import scenarios
    from washout_gym.envs.scenarios import library

    assert scenarios.SPLITS is SPLITS and library.SPLITS is SPLITS
    text = (REPO / "train" / "common" / "run_config.py").read_text()
    assert "{**ov[k], **v}" not in text  # the merge lives in envs/config/env.py only


def test_env_spec_builds_once(monkeypatch) -> None:
    from washout_gym.envs.config import reader
    from washout_gym.train.common.run_config import EnvSpec

    calls = {"n": 0}
    orig = reader.read_text

    def counting(*args, **kw):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        return orig(*args, **kw)

    monkeypatch.setattr(reader, "read_text", counting)
    spec = EnvSpec("pkg:env/spms.yaml", {"max_episode_steps": 5})
    first = spec.build()
    n = calls["n"]
    assert n >= 5  # env config, reference set, SPMS, FSAA, perception
    assert spec.build() is first and calls["n"] == n
    assert spec.build(scenarios={"names": ["steps-surge-s0"]}).scenario_names == \
        ("steps-surge-s0",)


def test_no_private_reader_state_read_outside_the_reader() -> None:
    offenders = []
    for p in list((REPO / "envs").rglob("*.py")) + list((REPO / "agents").rglob("*.py")) + \
            list((REPO / "train").rglob("*.py")):
        if p.name == "reader.py":
            continue
        if "._data" in p.read_text(encoding="utf-8"):
            offenders.append(str(p.relative_to(REPO)))
    assert not offenders


def test_record_does_not_import_the_recording_format() -> None:
    tree = ast.parse((REPO / "envs" / "scenarios" / "record.py").read_text())
    names = {getattr(n, "module", None) for n in ast.walk(tree)
             if isinstance(n, (ast.Import, ast.ImportFrom))}
    names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any(m and m.endswith("recordings") for m in names)


def test_yaml_alias_bomb_and_nesting(tmp_path: Path) -> None:
    lines = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    prev = "a"
    for n in "bcdefghij":
        lines.append(f"{n}: &{n} [" + ", ".join(["*" + prev] * 9) + "]")
        prev = n
    env = _shipped("env/spms.yaml")
    body = "\n".join(lines) + "\n" + yaml.safe_dump({k: v for k, v in env.items()
                                                    if k != "name"})
    (tmp_path / "bomb.yaml").write_text(body + "name: *j\n", encoding="utf-8")
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="expands to more than"):
        load_env_config(tmp_path / "bomb.yaml")
    assert time.perf_counter() - t0 < 2.0
    # small enough to load, still wrong-typed: the message quotes it short, fast
    (tmp_path / "small.yaml").write_text(
        "\n".join(lines[:5]) + "\n" + yaml.safe_dump({k: v for k, v in env.items()
                                                      if k != "name"}) + "name: *e\n")
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="key 'name'") as info:
        load_env_config(tmp_path / "small.yaml")
    assert time.perf_counter() - t0 < 2.0 and len(str(info.value)) < 600
    (tmp_path / "deep.yaml").write_text("a: " + "[" * 20000 + "]" * 20000 + "\n")
    with pytest.raises(ConfigError, match="nested"):
        load_env_config(tmp_path / "deep.yaml")
    (tmp_path / "dup.yaml").write_text(yaml.safe_dump(env) + "static: true\n")
    with pytest.raises(ConfigError, match="duplicate key 'static'"):
        load_env_config(tmp_path / "dup.yaml")


def test_messages_quote_short_and_plain(tmp_path: Path) -> None:
    import numpy as np

    with pytest.raises(ConfigError) as info:
        load_env_config(sim={"dt": np.float64(1.99)})
    assert "1.99" in str(info.value) and "np.float64" not in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_env_config(name="x" * 100_000 + "\x1b[2J")
    # a non-string value would be quoted; a string with a control character is refused
    assert len(str(info.value)) < 600 and "\x1b" not in str(info.value)
    with pytest.raises(ConfigError, match="control characters"):
        load_env_config(name="\x1b[31mred")


def test_read_limits_configurable() -> None:
    assert current_limits() == ReadLimits()
    with read_limits(config_bytes=100):
        with pytest.raises(ConfigError, match="config_bytes"):
            load_env_config("env/spms.yaml")
    load_env_config("env/spms.yaml")
    with pytest.raises(ConfigError, match="json_depth"):
        ReadLimits(json_depth=0)
    import os
    import subprocess
    import sys

    code = "from washout_gym.envs.util.reading import current_limits; print(current_limits())"
    for value, want in (("line_chars=5000,file_bytes=1e6", "line_chars=5000"),
                        ("nonsense=3", "WASHOUT_GYM_LIMITS: item 'nonsense=3' is not allowed")):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env={**os.environ, "WASHOUT_GYM_LIMITS": value})
        assert want in out.stdout + out.stderr
