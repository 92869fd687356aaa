"""Scenario record: validation, immutability, resampling, NPZ / CSV round trips."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.scenarios import Scenario, read_recording
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.units import G0


def make(n: int = 201, dt: float = 0.01, extras: bool = True) -> Scenario:
    t = np.arange(n) * dt
    f = np.column_stack([0.3 * np.sin(t), 0.1 * np.cos(2 * t), -G0 + 0.2 * np.sin(3 * t)])
    w = np.column_stack([0.05 * np.sin(t), 0.002 * t, -0.01 * np.cos(t)])
    return Scenario("demo", "fam", "synthetic", t, f, w,
                    np.gradient(w, t, axis=0) if extras else None,
                    np.cumsum(w, axis=0) * dt if extras else None,
                    {"a": 1, "b": [1.5, 2.5], "c": {"d": "x"}})


def test_fields_and_properties() -> None:
    sc = make()
    assert sc.n == 201 and sc.dt == pytest.approx(0.01) and sc.duration_s == pytest.approx(2.0)
    with pytest.raises(ValueError):
        sc.specific_force[0, 0] = 1.0  # read-only arrays
    with pytest.raises(TypeError):
        sc.params["a"] = 2  # type: ignore[index]
    with pytest.raises(AttributeError):
        sc.name = "other"  # type: ignore[misc]
    s = sc.summary()
    assert s["duration_s"] == pytest.approx(2.0) and len(s["peak_rate_deg_s"]) == 3


@pytest.mark.parametrize("bad", ["t0", "nonuniform", "shape", "nan", "source"])
def test_invalid_records_rejected(bad: str) -> None:
    t = np.arange(10) * 0.1
    f = np.tile([0.0, 0.0, -G0], (10, 1))
    w = np.zeros((10, 3))
    kw = dict(name="x", family="f", source="synthetic", t=t, specific_force=f, angular_rate=w)
    if bad == "t0":
        kw["t"] = t + 1.0
    elif bad == "nonuniform":
        kw["t"] = t ** 1.5
    elif bad == "shape":
        kw["angular_rate"] = np.zeros((10, 2))
    elif bad == "nan":
        f = f.copy()
        f[3, 1] = np.nan
        kw["specific_force"] = f
    else:
        kw["source"] = "elsewhere"
    with pytest.raises(ScenarioError):
        Scenario(**kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("extras", [True, False])
def test_npz_round_trip_exact(tmp_path, extras: bool) -> None:
    sc = make(extras=extras)
    back = Scenario.from_npz(sc.to_npz(tmp_path / "s.npz"))
    assert back.identical(sc)
    assert (back.angular_accel is None) == (not extras)
    assert dict(back.params) == dict(sc.params)


@pytest.mark.parametrize("extras", [True, False])
def test_csv_round_trip_exact(tmp_path, extras: bool) -> None:
    sc = make(n=2101, extras=extras)  # 21 s: long enough for the default episode minimum
    back = read_recording(sc.to_csv(tmp_path / "s.csv"))
    assert back.identical(sc)


def test_npz_tamper_detected(tmp_path) -> None:
    p = make().to_npz(tmp_path / "s.npz")
    data = bytearray(p.read_bytes())
    data[len(data) // 2] ^= 0xFF
    p.write_bytes(bytes(data))
    with pytest.raises(ScenarioError):
        Scenario.from_npz(p)
    p.write_bytes(b"")
    with pytest.raises(ScenarioError):
        Scenario.from_npz(p)


def test_resample_linear_and_grid() -> None:
    sc = make(n=1001, dt=0.01)
    r = sc.resample(0.1)
    assert r.dt == pytest.approx(0.1) and r.n == 101 and r.t[0] == 0.0
    assert r.duration_s <= sc.duration_s + 1e-12
    # a linear channel (q = 0.02 t) is reproduced exactly by linear interpolation
    np.testing.assert_allclose(r.angular_rate[:, 1], 0.002 * r.t, atol=1e-12)
    np.testing.assert_allclose(r.specific_force[:, 0], np.interp(r.t, sc.t,
                                                                 sc.specific_force[:, 0]))
    assert sc.resample(sc.dt) is sc
    with pytest.raises(ScenarioError):
        sc.resample(0.0)


@settings(max_examples=25, deadline=None)
@given(dt=st.floats(0.003, 0.5))
def test_resample_stays_within_signal_bounds(dt: float) -> None:
    sc = make(n=301)
    r = sc.resample(dt)
    assert r.t[-1] <= sc.t[-1] + 1e-9
    assert np.all(r.specific_force <= sc.specific_force.max(axis=0) + 1e-12)
    assert np.all(r.specific_force >= sc.specific_force.min(axis=0) - 1e-12)
