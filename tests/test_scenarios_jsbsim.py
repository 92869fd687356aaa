"""JSBSim-flown scenarios: physical invariants, determinism (also in another process), no
files written to the working directory."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.scenarios import jsbsim_flight as jsb
from washout_gym.envs.util.units import G0


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> ScenarioLibrary:
    return ScenarioLibrary.from_config(cache_dir=tmp_path_factory.getbasetemp() / "sc-cache")


def _configured_aircraft() -> list[str]:
    return list(ScenarioLibrary.from_config().aircraft)


@pytest.mark.parametrize("aircraft", _configured_aircraft())
def test_trimmed_level_flight_is_one_g_down(lib: ScenarioLibrary, aircraft: str, tmp_path,
                                           monkeypatch) -> None:
    """Every configured aircraft trims in level cruise (a trim failure is an error)."""
    monkeypatch.chdir(tmp_path)
    sc = jsb.fly(lib.aircraft[aircraft], "level", {"duration_s": 5.0, "condition": "cruise"},
                 0, name="level", family="test")
    assert os.listdir(tmp_path) == []  # nothing written to the cwd
    f = sc.specific_force
    theta = sc.attitude[:, 1]
    # level, unaccelerated: f = (g sin(theta), 0, -g cos(theta)) in body axes, about (0, 0, -g)
    assert np.all(np.abs(f[:, 2] + G0) < 0.05 * G0)
    assert np.all(np.abs(f[:, 1]) < 0.05)
    np.testing.assert_allclose(f[:, 0], G0 * np.sin(theta), atol=0.1)
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), G0, rtol=0.01)
    assert np.max(np.abs(sc.angular_rate)) < 0.005
    assert sc.dt == pytest.approx(1.0 / 120.0)


def test_coordinated_turn_small_lateral_force(lib: ScenarioLibrary) -> None:
    for name in ("transport_turn-s0", "light_aircraft-turn-s0"):
        sc = lib.get(name)
        phi = sc.attitude[:, 0]
        banked = np.abs(phi) > np.radians(12)
        assert banked.sum() > 5 / sc.dt
        fy = sc.specific_force[banked, 1]
        # uncoordinated, the sway cue would be g tan(phi) ~ 2-5 m/s²
        assert np.max(np.abs(fy)) < 0.3 * np.min(G0 * np.tan(np.abs(phi[banked])))
        assert np.mean(np.abs(fy)) < 0.35
        # load factor 1 / cos(phi) shows in the heave channel
        held = np.abs(phi) > 0.9 * np.max(np.abs(phi))
        nz = -sc.specific_force[held, 2] / G0
        np.testing.assert_allclose(nz, 1.0 / np.cos(phi[held]), rtol=0.06)
        # the turn comes out again: wings level at the end
        assert abs(phi[-1]) < np.radians(2)


def test_manoeuvre_signatures(lib: ScenarioLibrary) -> None:
    to = lib.get("transport_takeoff-s0")
    assert 1.0 < np.max(to.specific_force[: int(10 / to.dt), 0]) < 0.4 * G0  # thrust surge
    assert np.max(np.degrees(to.attitude[:, 1])) > 7.0  # rotation
    ef = lib.get("transport_engine_failure-s0")
    assert np.max(np.abs(ef.specific_force[:, 1])) > 0.5  # asymmetric thrust: sway cue
    assert np.max(np.abs(np.degrees(ef.angular_rate[:, 2]))) > 1.0  # and yaw
    ga = lib.get("transport_go_around-s0")
    assert np.degrees(ga.attitude[-1, 1] - ga.attitude[0, 1]) > 5.0
    ld = lib.get("transport_landing-s0")
    assert np.min(np.degrees(ld.attitude[:, 1])) < 1.5  # nose lowered after touchdown
    tb = lib.get("transport_turbulence-s0")
    assert np.std(tb.specific_force[:, 2]) > 0.2
    for name in lib.names():
        e = lib.entry(name)
        if e.source == "jsbsim":
            sc = lib.get(name)
            # JSBSim gear: a short touchdown spike (3-4.5 g for ~50 ms) on the 787-8; the
            # other types' landings are left out where the scripted flare lands harder
            assert np.max(np.abs(sc.specific_force)) < 5 * G0, name
            assert 20.0 <= sc.duration_s <= 60.0


_CHILD = """
import json, sys
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.scenarios import jsbsim_flight as jsb
lib = ScenarioLibrary.from_config(cache_dir=sys.argv[1])
p = {"duration_s": 8.0, "condition": "low", "w20_kts": 30.0, "severity": 4.0}
a = jsb.fly(lib.aircraft["light"], "turbulence", p, 5, name="d", family="f")
print(json.dumps({"fly": a.digest(), "synthetic": lib.get("dryden-moderate-s1").digest()}))
"""


def test_deterministic_in_process_and_in_another_process(lib: ScenarioLibrary,
                                                         tmp_path) -> None:
    p = {"duration_s": 8.0, "condition": "low", "w20_kts": 30.0, "severity": 4.0}
    a = jsb.fly(lib.aircraft["light"], "turbulence", p, 5, name="d", family="f")
    b = jsb.fly(lib.aircraft["light"], "turbulence", p, 5, name="d", family="f")
    c = jsb.fly(lib.aircraft["light"], "turbulence", p, 6, name="d", family="f")
    assert a.identical(b) and not a.identical(c)
    out = subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path)], capture_output=True,
                         text=True, check=True, env={**os.environ, "PYTHONHASHSEED": "123"})
    child = json.loads(out.stdout.strip().splitlines()[-1])
    assert child["fly"] == a.digest()
    assert child["synthetic"] == lib.get("dryden-moderate-s1").digest()


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="sockets are counted in /proc")
@pytest.mark.parametrize("aircraft", _configured_aircraft())
def test_configured_models_open_no_sockets_and_write_no_files(lib: ScenarioLibrary,
                                                               aircraft: str) -> None:
    sockets, files = jsb.model_side_effects(lib.aircraft[aircraft].model)
    assert sockets == 0 and files == []


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="sockets are counted in /proc")
def test_side_effect_check_finds_the_refused_models() -> None:
    sockets, _ = jsb.model_side_effects("737")
    assert sockets and sockets > 0
    assert jsb.model_side_effects("c172x")[1] == ["JSBout172B.csv"]
    assert jsb.model_side_effects("global5000")[1] == ["global5000.csv"]


def test_refused_models_and_trim_failure(lib: ScenarioLibrary) -> None:
    from dataclasses import replace

    from washout_gym.envs.config import Reader
    from washout_gym.envs.util.errors import ConfigError, ScenarioError

    with pytest.raises(ConfigError, match="sockets"):
        jsb.read_profile("x", Reader({"model": "737"}, "test.yaml", "aircraft.x."))
    # an impossible trim (a transport at 30 kt in cruise) fails cleanly, never hangs
    bad = replace(lib.aircraft["transport"], cruise=jsb.Condition(10000.0, 30.0))
    with pytest.raises(ScenarioError, match="trim failed"):
        jsb.fly(bad, "level", {"duration_s": 1.0, "condition": "cruise"}, 0, name="b",
                family="f")


_UNKNOWN_AIRCRAFT_CONFIG = """\
name: mine
description: one aircraft JSBSim does not ship
library_seed: 0
synthetic_dt_s: 0.01
recordings: {{min_duration_s: 20, files: []}}
aircraft:
  mine:
    model: {model}
    class: transport
    engines: 2
    cruise: {{altitude_ft: 10000, speed_kts: 250}}
    low: {{altitude_ft: 1500, speed_kts: 200}}
    approach: {{speed_kts: 145, flaps_norm: 1.0}}
    takeoff: {{vr_kts: 150, v1_kts: 145, start_kts: 60, flaps_norm: 0.5,
              rotate_pitch_deg: 12, rotate_rate_deg_s: 3}}
    gains: {{roll: [2.0, 0.5], pitch: [3.0, 1.0], yaw: 3.0, heading: [4.0, 2.0],
            altitude: [0.002, 0.02], speed: 0.05}}
families:
  mine_turn:
    source: jsbsim
    aircraft: mine
    split: train
    description: a turn
    seeds: {{train: [0]}}
    manoeuvres:
      turn: {{duration_s: 10, condition: cruise, entry_s: [2, 3], bank_deg: [15, 20],
             roll_rate_deg_s: 5.0, hold_s: [1, 2]}}
"""


@pytest.mark.parametrize("model", ["A380", "787-9", "../../../../tmp/plane"])
def test_unknown_aircraft_model_is_a_config_error(tmp_path, capsys, model: str) -> None:
    """A model JSBSim does not ship is refused when the config is read, naming the file, the
    key and the models allowed (it was JSBSim's own 'Could not open file' lines and 'could not
    load the bundled aircraft' without the key, once a flight was due; a path reached
    JSBSim's loader)."""
    from washout_gym.envs.util.errors import ConfigError
    from washout_gym.train.commands.cli import main

    cfg = tmp_path / "mine.yaml"
    cfg.write_text(_UNKNOWN_AIRCRAFT_CONFIG.format(model=model), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"mine\.yaml: key 'aircraft\.mine\.model'.*"
                                          r"bundled with JSBSim.*'787-8'"):
        ScenarioLibrary.from_config(cfg, cache_dir=tmp_path / "cache")
    assert main(["scenarios", "--config", str(cfg), "--cache-dir", str(tmp_path / "cache"),
                 "list"]) == 2
    err = capsys.readouterr().err
    assert "aircraft.mine.model" in err and "c172p" in err and "Traceback" not in err
    assert "Could not open file" not in err


def test_every_configured_model_is_bundled() -> None:
    lib = ScenarioLibrary.from_config()
    assert {ac.model for ac in lib.aircraft.values()} <= set(jsb.bundled_models())
    assert not set(jsb.REFUSED_MODELS) - set(jsb.bundled_models())
