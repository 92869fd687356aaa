"""Recordings of the held-out aircraft types that are not in the library (the final check on
aircraft the agents never saw): committed, valid, small, and remade by one command."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from washout_gym.envs.config import config_root
from washout_gym.envs.scenarios import ScenarioLibrary, read_recording
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.scenarios.fly_recordings import make_recordings

FOLDER = config_root() / "recordings" / "heldout_types"


def test_committed_recordings_are_unseen_held_out_types() -> None:
    lib = ScenarioLibrary.from_config()
    held = {ac.model for ac in lib.aircraft.values() if ac.heldout}
    files = sorted(FOLDER.glob("*.csv"))
    assert len(files) >= 8
    assert sum(f.stat().st_size for f in files) < 1_000_000
    models = set()
    for f in files:
        sc = read_recording(f, min_duration_s=20.0)
        assert sc.name not in lib and sc.family.startswith("unseen_")
        assert sc.params["aircraft"] in held
        models.add(sc.params["aircraft"])
    assert models == {"A320", "t6texan2"}


def _config(tmp_path: Path, aircraft: str) -> Path:
    p = tmp_path / "flights.yaml"
    p.write_text(yaml.safe_dump({
        "library": str(config_root() / "scenarios.yaml"), "dt_s": 0.05, "digits": 6,
        "output": "out", "flights": [{
            "name": "t6-check", "family": "unseen_t6", "aircraft": aircraft,
            "manoeuvre": "turbulence", "seed": 5,
            "params": {"duration_s": 21, "condition": "low", "w20_kts": [20, 25],
                       "severity": [3, 4]}}]}))
    return p


def test_make_recordings_flies_and_writes(tmp_path: Path) -> None:
    (f,) = make_recordings(_config(tmp_path, "trainer"), progress=False)
    sc = read_recording(f, min_duration_s=20.0)
    assert sc.family == "unseen_t6" and sc.dt == pytest.approx(0.05)
    assert sc.angular_accel is None and sc.attitude is not None
    with pytest.raises(ConfigError, match="held-out type"):
        make_recordings(_config(tmp_path, "transport"), progress=False)
