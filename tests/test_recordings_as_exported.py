"""Recordings as JSBSim exports them enter as they are (issue: real flights as exported).

Each flight here is flown by JSBSim at test time (``tests/jsbsim_exports.py``) and written in
its own conventions: psi in [0, 2 pi) (a heading through north jumps by 2 pi), phi wrapping at
+-pi in a full roll, the Euler angles jumping by pi through theta = +-90 deg in a loop, rates in
rad/s and specific force in ft/s². ``scenarios import`` accepts each and ``evaluate
--recordings`` flies it; the mislabel checks still refuse rates in deg/s and angles in degrees
labelled rad. Time bases: a real telemetry stream with +-20 % jitter or 5 % dropped samples is
resampled onto a regular grid (and says so); a gap beyond the ``gap_s`` limit is refused, naming
its time and length.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import jsbsim_exports as J
import numpy as np
import pytest

from washout_gym.envs.scenarios.attitude import principal_euler, window_rotations
from washout_gym.envs.scenarios.recordings import read_recording
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.train.commands.cli import main


@pytest.fixture(scope="module")
def flights() -> dict[str, np.ndarray]:
    """Every manoeuvre of ``jsbsim_exports`` at 30 Hz (JSBSim's 120 Hz, every 4th step)."""
    return {m: J.fly(m) for m in J.MANOEUVRES}


@pytest.fixture(scope="module")
def exported(flights: dict[str, np.ndarray], tmp_path_factory: pytest.TempPathFactory
             ) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("exports")
    return {m: J.write_csv(d / f"{m}.csv", r, f"jsbsim-{m}") for m, r in flights.items()}


def test_the_flights_wrap_as_jsbsim_writes_them(flights: dict[str, np.ndarray]) -> None:
    """The premise: the exports really contain the jumps a non-periodic reader trips on."""
    def jumps(col: np.ndarray, size: float = np.pi, within: int = 1) -> int:
        return int(np.sum(np.abs(col[within:] - col[:-within]) > size))

    psi = {m: r[:, 12] for m, r in flights.items()}
    assert all(p.min() >= 0.0 and p.max() <= 2 * np.pi for p in psi.values())
    assert jumps(psi["heading_both_ways"]) >= 2                  # across north and back
    assert jumps(flights["aileron_roll"][:, 10]) >= 1            # phi wraps at +-pi
    loop = flights["loop"]
    assert loop[:, 11].max() > np.radians(89.0) and jumps(loop[:, 10], 2.5, 3) >= 1   # over the top
    headings = np.unwrap(psi["orbits"])
    assert headings.max() - headings.min() > 3 * 2 * np.pi       # several full headings


@pytest.mark.parametrize("manoeuvre", list(J.MANOEUVRES))
def test_scenarios_import_accepts_the_export(manoeuvre: str, exported: dict[str, Path],
                                              flights: dict[str, np.ndarray],
                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios", "import", str(exported[manoeuvre])]) == 0
    assert "valid recording" in capsys.readouterr().out
    sc = read_recording(exported[manoeuvre])
    att = sc.attitude
    assert att is not None
    assert np.abs(att[:, [0, 2]]).max() <= np.pi and np.abs(att[:, 1]).max() <= np.pi / 2
    # the same attitudes as JSBSim's, wrapped: every rotation between samples is unchanged
    raw = flights[manoeuvre][:, 10:13]
    np.testing.assert_allclose(window_rotations(att, 1), window_rotations(raw, 1), atol=1e-8)


def test_evaluate_flies_every_export(exported: dict[str, Path], tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "eval"
    rc = main(["evaluate", "--agents", "reference", "--recordings",
               *[str(p) for p in exported.values()], "--output", str(out), "--no-progress"])
    assert rc == 0, capsys.readouterr().out
    with (out / "results.csv").open() as fh:
        got = list(csv.DictReader(fh))
    assert sorted(r["scenario"] for r in got) == sorted(f"jsbsim-{m}" for m in J.MANOEUVRES)
    assert all(np.isfinite(float(r["perceived_error_rms"])) and
               float(r["perceived_error_rms"]) > 0 for r in got)
    assert all(float(r["stroke_violations"]) == 0 for r in got)


@pytest.mark.parametrize("manoeuvre", ["aileron_roll", "loop"])
def test_degrees_labelled_rad_are_still_refused(manoeuvre: str, flights: dict[str, np.ndarray],
                                                tmp_path: Path) -> None:
    rows = flights[manoeuvre].copy()
    rates = rows.copy()
    rates[:, 4:7] = np.degrees(rates[:, 4:7])
    with pytest.raises(ScenarioError, match="rad_s.*implausible"):
        read_recording(J.write_csv(tmp_path / "rates.csv", rates, "x"))
    angles = rows.copy()
    angles[:, 10:13] = np.degrees(angles[:, 10:13])
    with pytest.raises(ScenarioError, match="attitude_consistency"):
        read_recording(J.write_csv(tmp_path / "angles.csv", angles, "x"))


def test_any_real_angle_is_wrapped_on_reading(flights: dict[str, np.ndarray], tmp_path: Path
                                              ) -> None:
    """The roll unwrapped by hand (phi to 2 pi and beyond) and the heading shifted by whole
    turns read as the same scenario as the export."""
    rows = flights["aileron_roll"].copy()
    rows[:, 10] = np.unwrap(rows[:, 10])
    rows[:, 12] += 4 * np.pi
    assert np.abs(rows[:, 10]).max() > 5.0
    a = read_recording(J.write_csv(tmp_path / "unwrapped.csv", rows, "x"))
    b = read_recording(J.write_csv(tmp_path / "as-is.csv", flights["aileron_roll"], "x"))
    np.testing.assert_allclose(window_rotations(a.attitude, 1), window_rotations(b.attitude, 1),
                               atol=1e-8)
    assert np.abs(a.attitude[:, 0]).max() <= np.pi


def test_principal_euler_keeps_in_range_triples_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    inside = np.stack([rng.uniform(-np.pi, np.pi, 500), rng.uniform(-np.pi / 2, np.pi / 2, 500),
                       rng.uniform(-np.pi, np.pi, 500)], axis=1)
    assert principal_euler(inside) is inside
    beyond = inside + rng.integers(-3, 4, inside.shape) * np.pi
    out = principal_euler(beyond)
    assert np.abs(out[:, 1]).max() <= np.pi / 2 and np.abs(out[:, [0, 2]]).max() <= np.pi
    np.testing.assert_allclose(window_rotations(np.concatenate([inside[:1], out[:1]]), 1),
                               window_rotations(np.concatenate([inside[:1], beyond[:1]]), 1),
                               atol=1e-12)


# -- time bases --------------------------------------------------------------------------------


def test_jittered_time_base_is_resampled(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                         ) -> None:
    """Telemetry at a nominal 12 Hz whose samples come +-20 % early or late (JSBSim's 120 Hz
    steps picked at jittered times)."""
    fine = J.fly("heading_both_ways", every=1)
    rng = np.random.default_rng(5)
    idx = np.arange(0, fine.shape[0] - 3, 10) + rng.integers(-2, 3, (fine.shape[0] - 3) // 10
                                                               + 1)
    idx = np.unique(np.clip(idx, 0, fine.shape[0] - 1))
    p = J.write_csv(tmp_path / "jitter.csv", fine[idx], "jittered")
    sc = read_recording(p)
    tb = sc.params["time_base"]
    assert tb["resampled_to_dt_s"] == pytest.approx(10 / 120.0)
    assert tb["samples_read"] == idx.size and tb["interval_max_s"] > 1.15 * 10 / 120.0
    assert np.allclose(np.diff(sc.t), sc.dt)
    # the resampled flight is the flight: close to JSBSim's own samples at the grid times
    ref = fine[np.rint(sc.t / (1 / 120.0)).astype(int)]
    err = sc.angular_rate - ref[:, 4:7]
    assert np.sqrt(np.mean(err ** 2)) < 0.05 * np.sqrt(np.mean(ref[:, 4:7] ** 2))
    assert main(["scenarios", "import", str(p)]) == 0
    assert "resampled" in capsys.readouterr().out


def test_dropped_samples_are_resampled(tmp_path: Path) -> None:
    rows = J.fly("aileron_roll")                     # 30 Hz
    rng = np.random.default_rng(8)
    keep = np.flatnonzero(rng.uniform(size=rows.shape[0]) > 0.05)
    keep = np.union1d(keep, [0, rows.shape[0] - 1])
    p = J.write_csv(tmp_path / "dropped.csv", rows[keep], "dropped")
    sc = read_recording(p)
    tb = sc.params["time_base"]
    assert tb["resampled_to_dt_s"] == pytest.approx(4 / 120.0)
    assert 0.03 * rows.shape[0] < tb["dropped_samples_est"] < 0.08 * rows.shape[0]
    out = tmp_path / "eval"
    assert main(["evaluate", "--agents", "reference", "--recordings", str(p), "--output",
                 str(out), "--no-progress"]) == 0
    report = (out / "report.md").read_text()
    assert "resampled" in report and "dropped" in report


def test_a_gap_beyond_the_bound_is_refused_with_its_time_and_length(tmp_path: Path) -> None:
    rows = J.fly("loop")                              # 30 Hz
    t = rows[:, 0]
    keep = (t < 40.0) | (t > 41.2)                    # 1.2 s missing from t = 40 s
    with pytest.raises(ScenarioError, match=r"gap of 1\.2\d* s .* from t = 39\.9\d* to "
                                            r"41\.2\d*.*gap_s"):
        read_recording(J.write_csv(tmp_path / "gap.csv", rows[keep], "gap"))
    # allowed explicitly, it is resampled like any gap
    text = (tmp_path / "gap.csv").read_text().replace(
        "# family:", '# params: {"plausibility": {"gap_s": 2.0}}\n# family:')
    (tmp_path / "gap2.csv").write_text(text)
    sc = read_recording(tmp_path / "gap2.csv")
    assert json.loads(json.dumps(dict(sc.params)))["time_base"]["interval_max_s"] > 1.2
