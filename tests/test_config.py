"""Config validation: each kind of bad value is an error naming the file, the key, the value and
what is allowed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from washout_gym.envs.config import (
    PARAM_NAMES,
    config_root,
    load_fsaa,
    load_perception,
    load_spms,
    load_washout,
)
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.units import DEG, FT


def _write(tmp_path: Path, name: str, data: object) -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _shipped(name: str) -> dict:
    return yaml.safe_load((config_root() / name).read_text())


def test_shipped_configs_load_in_si() -> None:
    spms = load_spms()
    assert spms.geometry.upper.shape == (6, 3)
    assert spms.geometry.leg_min == pytest.approx(8.60 * FT)
    assert spms.geometry.leg_max == pytest.approx(13.58 * FT)
    assert spms.geometry.neutral_height == pytest.approx(8.33 * FT)
    assert spms.limits.position[0] == pytest.approx(3.75 * FT)
    assert spms.limits.position[3] == pytest.approx(0.38)  # radians stay radians
    fsaa = load_fsaa()
    assert fsaa.provisional is True
    assert fsaa.limits.position[1] == pytest.approx(40 * FT)
    w = load_washout()
    assert len(w.values) == len(PARAM_NAMES)
    assert w["tilt_rate_max"] == pytest.approx(3 * DEG)
    assert w["omega_z"] == pytest.approx(1.2)
    p = load_perception()
    assert p.canal_threshold[0] == pytest.approx(3.0 * DEG)
    assert load_washout("washout/reference_fsaa.yaml")["gain_y"] == pytest.approx(0.8)


def test_fsaa_file_says_provisional() -> None:
    text = (config_root() / "fsaa.yaml").read_text()
    assert "PROVISIONAL" in text


@pytest.mark.parametrize("mutate, key, words", [
    (lambda d: d.update(colour="red"), "colour", "unknown key"),
    (lambda d: d["geometry"].pop("leg_max"), "geometry.leg_max", "missing key"),
    (lambda d: d["geometry"].update(leg_min="short"), "geometry.leg_min", "a number"),
    (lambda d: d["geometry"].update(leg_min=-1.0), "geometry.leg_min", "in (0"),
    (lambda d: d["geometry"].update(leg_min=14.0), "geometry.leg_min", "below"),
    (lambda d: d["limits"].update(velocity=[1, 2, 3]), "limits.velocity", "list of 6"),
    (lambda d: d["limits"]["position"].__setitem__(0, -3.75), "limits.position[0]", "in (0"),
    (lambda d: d.update(length_unit="yards"), "length_unit", "one of"),
    (lambda d: d["geometry"].update(neutral_height=2.0), "geometry", "neutral pose"),
    (lambda d: d["geometry"]["upper"].__setitem__(0, [1.0, 2.0]), "geometry.upper[0]",
     "list of 3"),
])
def test_spms_bad_values(tmp_path: Path, mutate, key: str, words: str) -> None:
    data = _shipped("spms.yaml")
    mutate(data)
    path = _write(tmp_path, "bad_spms.yaml", data)
    with pytest.raises(ConfigError) as err:
        load_spms(path)
    msg = str(err.value)
    assert "bad_spms.yaml" in msg
    assert key in msg
    assert words in msg


@pytest.mark.parametrize("section, axis, key, value, words", [
    ("translational", "x", "omega", -1.0, "in ["),
    ("translational", "y", "gain", "big", "a number"),
    ("translational", "z", "zeta", float("nan"), "finite"),
    ("rotational", "roll", "omega", 0.0, "in ["),
    ("rotational", "pitch", "zeta", 0.7, "unknown key"),
])
def test_washout_bad_values(tmp_path: Path, section: str, axis: str, key: str, value: object,
                            words: str) -> None:
    data = _shipped("washout/reference_spms.yaml")
    data[section][axis][key] = value
    path = _write(tmp_path, "bad_washout.yaml", data)
    with pytest.raises(ConfigError) as err:
        load_washout(path)
    msg = str(err.value)
    assert "bad_washout.yaml" in msg and f"{section}.{axis}" in msg and words in msg


def test_tilt_rate_range_is_checked_in_file_units(tmp_path: Path) -> None:
    data = _shipped("washout/reference_spms.yaml")
    data["tilt"]["rate_limit_deg_s"] = 90.0
    with pytest.raises(ConfigError, match=r"tilt.rate_limit_deg_s.*in \[0, 30\]"):
        load_washout(_write(tmp_path, "w.yaml", data))


def test_not_yaml_and_not_mapping(tmp_path: Path) -> None:
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_spms(p)
    p.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match="must be a mapping"):
        load_spms(p)
    with pytest.raises(ConfigError, match="not found"):
        load_spms(tmp_path / "missing.yaml")


def test_perception_bad_threshold(tmp_path: Path) -> None:
    data = _shipped("perception.yaml")
    data["canals"]["threshold_deg_s"] = [3.0, 0.0, 2.6]
    with pytest.raises(ConfigError, match=r"canals.threshold_deg_s\[1\]"):
        load_perception(_write(tmp_path, "p.yaml", data))


def test_washout_params_replace_and_vector() -> None:
    w = load_washout()
    w2 = w.replace(gain_x=0.9)
    assert w2["gain_x"] == 0.9 and w["gain_x"] == 0.5
    assert np.array_equal(w2.vector()[1:], w.vector()[1:])
    with pytest.raises(ConfigError, match="unknown washout parameter"):
        w.replace(gain_w=1.0)
