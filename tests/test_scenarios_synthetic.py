"""Synthetic families: each has the amplitude / spectrum its parameters say (docs/physics.md §7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.scenarios import dryden as dr
from washout_gym.envs.scenarios import synthetic as syn
from washout_gym.envs.util.units import DEG, G0


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> ScenarioLibrary:
    return ScenarioLibrary.from_config(cache_dir=tmp_path_factory.getbasetemp() / "sc-cache")


def _signal(sc, axis: str) -> np.ndarray:
    i = syn.AXES.index(axis)
    if i < 3:
        return sc.specific_force[:, i] - (np.array([0.0, 0.0, -G0])[i])
    return sc.angular_rate[:, i - 3]


def _others_quiet(sc, axis: str) -> None:
    for other in syn.AXES:
        if other != axis:
            assert np.max(np.abs(_signal(sc, other))) == 0.0


def _family(lib: ScenarioLibrary, fam: str) -> list[str]:
    return list(lib.families()[fam].names)


def test_steps_and_pulses_amplitude(lib: ScenarioLibrary) -> None:
    for fam in ("steps", "pulses"):
        for name in _family(lib, fam):
            sc = lib.get(name)
            p = sc.params
            axis, amp = p["axis"], p["amplitude_si"]
            sig = _signal(sc, axis)
            lo, hi = (0.05 * G0, 0.3 * G0) if axis in syn.TRANSLATIONAL else (3 * DEG, 20 * DEG)
            assert lo <= abs(amp) <= hi
            assert np.max(np.abs(sig)) == pytest.approx(abs(amp), rel=1e-12)
            assert np.all(sig[sc.t < p["onset_s"]] == 0.0)
            if fam == "steps":
                assert sig[-1] == pytest.approx(amp)
            else:
                assert sig[-1] == 0.0
                on = (sc.t > p["onset_s"] + p["rise_s"]) & (sc.t < p["onset_s"] + p["width_s"])
                np.testing.assert_allclose(sig[on], amp)
            _others_quiet(sc, axis)
            assert 20.0 <= sc.duration_s <= 60.0


@pytest.mark.parametrize("fam, band", [("sines_low", (0.1, 0.6)), ("sines", (0.6, 3.5)),
                                       ("sines_high", (3.5, 16.0))])
def test_sines_frequency_and_amplitude(lib: ScenarioLibrary, fam: str,
                                       band: tuple[float, float]) -> None:
    for name in _family(lib, fam):
        sc = lib.get(name)
        p = sc.params
        sig = _signal(sc, p["axis"])
        mid = (sc.t > p["fade_s"]) & (sc.t < sc.duration_s - p["fade_s"])
        # least-squares fit at the declared frequency recovers the declared amplitude
        X = np.column_stack([np.sin(p["omega_rad_s"] * sc.t[mid]),
                             np.cos(p["omega_rad_s"] * sc.t[mid])])
        coef, *_ = np.linalg.lstsq(X, sig[mid], rcond=None)
        assert math.hypot(*coef) == pytest.approx(abs(p["amplitude_si"]), rel=1e-9)
        assert band[0] <= p["omega_rad_s"] <= band[1]
        _others_quiet(sc, p["axis"])


@pytest.mark.parametrize("fam", ["multisine", "multisines"])
def test_multisine_rms_and_lines(lib: ScenarioLibrary, fam: str) -> None:
    for name in _family(lib, fam):
        sc = lib.get(name)
        comps = sc.params["components"]
        for axis, c in comps.items():
            sig = _signal(sc, axis)
            mid = (sc.t > 2.0) & (sc.t < sc.duration_s - 2.0)
            X = np.column_stack([f(w * sc.t[mid]) for w in c["omega_rad_s"]
                                 for f in (np.sin, np.cos)])
            coef, *_ = np.linalg.lstsq(X, sig[mid], rcond=None)
            amps = np.hypot(coef[0::2], coef[1::2])
            np.testing.assert_allclose(amps, c["amplitude_si"], rtol=1e-6)
            # equal amplitudes a = rms sqrt(2/K) give the declared RMS
            assert np.sqrt(np.sum(amps**2) / 2) == pytest.approx(c["rms_si"], rel=1e-6)


def test_omct_frequencies_and_channels(lib: ScenarioLibrary) -> None:
    names = _family(lib, "omct")
    assert len(names) == 6 * 12
    assert [syn.omct_omega(k) for k in syn.OMCT_K] == pytest.approx(
        [10 ** (k / 5) for k in range(-5, 7)])
    assert syn.omct_omega(-5) == pytest.approx(0.1) and syn.omct_omega(6) == pytest.approx(
        15.8489, rel=1e-4)
    seen = set()
    for name in names:
        sc = lib.get(name)
        p = sc.params
        assert lib.split_of(name) == "heldout"
        seen.add((p["channel"], p["k"]))
        assert p["omega_rad_s"] == pytest.approx(10 ** (p["k"] / 5))
        sig = _signal(sc, p["channel"])
        np.testing.assert_allclose(sig, p["amplitude_si"] * np.sin(p["omega_rad_s"] * sc.t),
                                   atol=1e-12)
        _others_quiet(sc, p["channel"])
        assert 20.0 - 1e-9 <= sc.duration_s <= 60.0 + 1e-9
    assert seen == {(c, k) for c in syn.AXES for k in range(-5, 7)}
    assert "surge->pitch" in syn.OMCT_TESTS["surge"] and "sway->roll" in syn.OMCT_TESTS["sway"]


def _welch(x: np.ndarray, dt: float, nseg: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD per rad/s (Hann, 50 % overlap)."""
    w = np.hanning(nseg)
    step = nseg // 2
    segs = [x[i:i + nseg] for i in range(0, len(x) - nseg + 1, step)]
    spec = np.mean([np.abs(np.fft.rfft((s - s.mean()) * w)) ** 2 for s in segs], axis=0)
    p_hz = 2.0 * spec * dt / np.sum(w**2)
    omega = 2 * np.pi * np.fft.rfftfreq(nseg, dt)
    return omega, p_hz / (2 * np.pi)


def test_dryden_discretisation_variance_exact() -> None:
    s = dr.low_altitude_scales(300.0, 15.4)
    A, B, C = dr.gust_system(s, 70.0, 40.0)
    Ad, G = dr.discretise(A, B, dr.NOISE_INTENSITY, 0.01)
    var = np.diag(C @ dr.stationary_covariance(Ad, G) @ C.T)
    om = np.logspace(-5, 4, 200001)
    for i, c in enumerate("uvwpqr"):
        assert var[i] == pytest.approx(np.trapezoid(dr.psd(c, om, s, 70.0, 40.0), om), rel=2e-3)
    assert var[2] == pytest.approx(s.sigma_w**2, rel=1e-3)


def test_dryden_spectrum_matches_psd() -> None:
    p = dr.DrydenParams(duration_s=2400.0, altitude_m=300.0, airspeed_m_s=70.0, wingspan_m=40.0,
                        gust_sensitivity_1_s=(0.03, 0.15, 0.6), rate_gain=1.0,
                        w20_m_s={"moderate": 15.4})
    sc = dr.dryden("d", "dryden", "moderate", np.random.default_rng(3), p, 0.05)
    s = dr.low_altitude_scales(300.0, 15.4)
    for j, comp, gain in ((0, "u", 0.03), (1, "v", 0.15), (2, "w", 0.6)):
        x = (sc.specific_force[:, j] - (-G0 if j == 2 else 0.0)) / gain
        om, est = _welch(x, 0.05, 2048)
        band = (om > 0.1) & (om < 5.0)
        ratio = est[band] / dr.psd(comp, om[band], s, 70.0, 40.0)
        assert abs(np.mean(np.log(ratio))) < 0.15, comp   # level right within ~15 %
        assert np.all(np.abs(np.log(ratio)) < 1.0), comp  # shape right everywhere in band
    for j, comp in ((0, "p"), (1, "q"), (2, "r")):
        om, est = _welch(sc.angular_rate[:, j], 0.05, 2048)
        band = (om > 0.1) & (om < 5.0)
        ratio = est[band] / dr.psd(comp, om[band], s, 70.0, 40.0)
        assert abs(np.mean(np.log(ratio))) < 0.2, comp


@pytest.mark.parametrize("fam", ["dryden", "dryden_low"])
def test_dryden_family_intensity(lib: ScenarioLibrary, fam: str) -> None:
    for name in _family(lib, fam):
        sc = lib.get(name)
        p = sc.params
        assert p["scales"]["sigma_w_m_s"] == pytest.approx(0.1 * p["w20_m_s"])
        dz = sc.specific_force[:, 2] + G0
        # 40 s is a short sample of a stationary process: within a factor 2 of sigma
        k_z = p["gust_sensitivity_1_s"][2]
        assert 0.5 < dz.std() / (k_z * p["scales"]["sigma_w_m_s"]) < 2.0


def test_same_seed_same_scenario_bit_for_bit(lib: ScenarioLibrary, tmp_path) -> None:
    other = ScenarioLibrary.from_config(cache_dir=tmp_path)
    for name in ("steps-roll-s0", "sines-heave-s1", "dryden-light-s0", "multisine-lateral-s1",
                 "omct-pitch-k+2"):
        assert other.get(name).identical(lib.get(name))
    assert not lib.get("steps-roll-s0").identical(lib.get("steps-roll-s1"))
