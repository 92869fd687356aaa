"""Users' recordings: the declared-units format and every validation error (file, line,
column named)."""

from __future__ import annotations

import numpy as np
import pytest

from washout_gym.envs.config import config_root
from washout_gym.envs.scenarios import read_recording
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.units import DEG, FT, G0

HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s"


def rows(n: int = 300, dt: float = 0.1) -> list[list[float]]:
    return [[i * dt, 0.1, 0.0, -G0, 0.01, 0.0, 0.0] for i in range(n)]


def write(tmp_path, data: list[list[float]] | None = None, header: str = HEADER,
          extra: str = "", name: str = "rec.csv") -> str:
    p = tmp_path / name
    body = "\n".join(",".join(repr(v) for v in r) for r in (rows() if data is None else data))
    p.write_text(extra + header + "\n" + body + "\n")
    return str(p)


def test_example_file_imports() -> None:
    sc = read_recording(config_root() / "recordings" / "example.csv")
    assert sc.name == "recording-example" and sc.source == "file"
    assert sc.attitude is not None and sc.angular_accel is not None
    assert 20.0 <= sc.duration_s <= 60.0 and sc.n < 1000
    assert abs(np.mean(sc.specific_force[:20, 2]) + G0) < 0.1 * G0


def test_declared_units_converted(tmp_path) -> None:
    # rolling at 1 deg/s from phi = 5 deg (attitude and rates must agree)
    data = [[i * 100.0, 1.0, 0.0, -1.0, 1.0, 0.0, 0.0, 5.0 + 0.1 * i, 0.0, 0.0]
            for i in range(300)]
    p = write(tmp_path, data, "t_ms,fx_ft_s2,fy_g,fz_g,p_deg_s,q_deg_s,r_deg_s,"
                              "phi_deg,theta_deg,psi_deg", "# name: unitsy\n# family: mine\n")
    sc = read_recording(p)
    assert sc.name == "unitsy" and sc.family == "mine"
    assert sc.dt == pytest.approx(0.1)
    assert sc.specific_force[0] == pytest.approx([FT, 0.0, -G0])
    assert sc.angular_rate[0, 0] == pytest.approx(1 * DEG)
    assert sc.attitude[0, 0] == pytest.approx(5 * DEG)


def test_time_offset_and_rounding_regularised(tmp_path) -> None:
    data = rows()
    for i, r in enumerate(data):
        r[0] = round(5.0 + i * 0.1 + (0.0004 if i % 2 else 0.0), 4)
    sc = read_recording(write(tmp_path, data))
    assert sc.t[0] == 0.0 and sc.params["t0_s"] == pytest.approx(5.0)


def test_npz_columns(tmp_path) -> None:
    d = np.array(rows())
    p = tmp_path / "rec.npz"
    np.savez(p, **{k: d[:, j] for j, k in enumerate(HEADER.split(","))})
    sc = read_recording(p)
    assert sc.n == 300 and sc.angular_rate[0, 0] == 0.01


def _err(tmp_path, match: str, **kw) -> None:
    with pytest.raises(ScenarioError, match=match):
        read_recording(write(tmp_path, **kw), min_duration_s=kw.pop("min_duration_s", 20.0)
                       if "min_duration_s" in kw else 20.0)


def test_missing_column(tmp_path) -> None:
    data = [r[:-1] for r in rows()]
    with pytest.raises(ScenarioError, match=r"rec\.csv: missing column\(s\) \['r'\]"):
        read_recording(write(tmp_path, data, HEADER.rsplit(",", 1)[0]))


def test_unknown_column_and_unit(tmp_path) -> None:
    data = [r + [1.0] for r in rows()]
    with pytest.raises(ScenarioError, match=r"rec\.csv: line 1: unknown column 'speed_kts'"):
        read_recording(write(tmp_path, data, HEADER + ",speed_kts"))
    with pytest.raises(ScenarioError, match=r"column 'fx_furlong'.*unknown unit"):
        read_recording(write(tmp_path, header=HEADER.replace("fx_m_s2", "fx_furlong")))


def test_partial_optional_group(tmp_path) -> None:
    data = [r + [0.0] for r in rows()]
    with pytest.raises(ScenarioError, match="all of"):
        read_recording(write(tmp_path, data, HEADER + ",phi_rad"))


def test_non_monotonic_time(tmp_path) -> None:
    data = rows()
    data[50][0] = data[48][0]
    # line 1 is the header, data row i is on line i + 2
    with pytest.raises(ScenarioError, match=r"rec\.csv: line 52, column 't_s'.*increas"):
        read_recording(write(tmp_path, data))


def test_irregular_time(tmp_path) -> None:
    """A short hole in the time base is resampled (and said so); one beyond ``gap_s`` is
    refused at its line."""
    data = rows()
    for r in data[100:]:
        r[0] += 0.05
    sc = read_recording(write(tmp_path, data))
    assert sc.params["time_base"]["interval_max_s"] == pytest.approx(0.05 + data[1][0])
    assert np.allclose(np.diff(sc.t), sc.dt)
    for r in data[100:]:
        r[0] += 1.0
    with pytest.raises(ScenarioError, match=r"line 102, column 't_s': a gap of 1\.15 s"):
        read_recording(write(tmp_path, data))


@pytest.mark.parametrize("note", ['{"samples_read": 3}', '5', '"resampled"',
                                  '{"samples_read": 1, "interval_min_s": "x", '
                                  '"interval_max_s": 1, "dropped_samples_est": 0, '
                                  '"resampled_to_dt_s": 0.01, "samples": 5, "jitter_rms": 0, '
                                  '"method": "m"}'])
def test_made_up_time_base_note_is_refused(tmp_path, note: str) -> None:
    """``params['time_base']`` is the reader's own note (printed by ``scenarios import`` and
    in the evaluation report); a file's made-up one was a KeyError / ValueError traceback
    there, now an error naming the key and what it must hold."""
    extra = f'# params: {{"time_base": {note}}}\n'
    with pytest.raises(ScenarioError, match=r"rec\.csv: params\['time_base'\].*not allowed.*"
                                            r"resampled_to_dt_s"):
        read_recording(write(tmp_path, extra=extra))


def test_time_base_note_survives_a_round_trip(tmp_path) -> None:
    """The note of a resampled recording has exactly the documented keys and reads back
    from the recording ``Scenario.to_csv`` writes; the import summary prints it."""
    from washout_gym.envs.scenarios.recordings import TIME_BASE_FIELDS
    from washout_gym.train.scenarios.scenario_report import describe_time_base

    data = rows()
    for r in data[100:]:
        r[0] += 0.05
    sc = read_recording(write(tmp_path, data))
    assert set(sc.params["time_base"]) == set(TIME_BASE_FIELDS)
    again = read_recording(sc.to_csv(tmp_path / "again.csv"))
    assert again.identical(sc)
    assert describe_time_base(again) is not None


def test_nan_and_text(tmp_path) -> None:
    data = rows()
    data[10][5] = float("nan")
    with pytest.raises(ScenarioError, match=r"line 12, column 'q_rad_s'.*not finite"):
        read_recording(write(tmp_path, data))
    p = tmp_path / "t.csv"
    p.write_text(HEADER + "\n0,0,0,-9.8,0,0,zero\n")
    with pytest.raises(ScenarioError, match=r"t\.csv: line 2, column 'r_rad_s'.*not a number"):
        read_recording(p)


def test_beyond_ten_g(tmp_path) -> None:
    data = rows()
    data[20][3] = -11 * G0
    with pytest.raises(ScenarioError, match=r"line 22, column 'fz_m_s2'.*implausible"):
        read_recording(write(tmp_path, data))


def test_gravity_missing(tmp_path) -> None:
    data = rows()
    for r in data:
        r[3] = 0.0
    with pytest.raises(ScenarioError, match="gravity"):
        read_recording(write(tmp_path, data))


def test_too_short(tmp_path) -> None:
    with pytest.raises(ScenarioError, match=r"lasts 9\.9 s.*too short.*20 s"):
        read_recording(write(tmp_path, rows(100)))
    assert read_recording(write(tmp_path, rows(100)), min_duration_s=5.0).n == 100


def test_empty_and_truncated(tmp_path) -> None:
    p = tmp_path / "e.csv"
    p.write_text("")
    with pytest.raises(ScenarioError, match=r"e\.csv: the file is empty"):
        read_recording(p)
    p.write_text("# only a comment\n")
    with pytest.raises(ScenarioError, match="no header"):
        read_recording(p)
    p.write_text(HEADER + "\n")
    with pytest.raises(ScenarioError, match="no data rows"):
        read_recording(p)
    good = (tmp_path / "g.csv")
    text = open(write(tmp_path)).read()
    good.write_text(text[: len(text) - 25])  # cut in the middle of the last row
    with pytest.raises(ScenarioError, match=r"g\.csv: line \d+: \d fields.*truncated"):
        read_recording(good)
    npz = tmp_path / "x.npz"
    d = np.array(rows())
    np.savez(npz, **{k: d[:, j] for j, k in enumerate(HEADER.split(","))})
    npz.write_bytes(npz.read_bytes()[:200])
    with pytest.raises(ScenarioError, match=r"x\.npz.*truncated"):
        read_recording(npz)


def test_wrong_suffix_and_missing_file(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="not found"):
        read_recording(tmp_path / "nope.csv")
    p = tmp_path / "a.txt"
    p.write_text("x")
    with pytest.raises(ScenarioError, match=r"\.csv, \.npz"):
        read_recording(p)


def test_missing_file_and_folder_are_told_apart(tmp_path) -> None:
    """A folder given as a recording was 'recording file not found'; it exists, so the
    error says what it is and what a recording is."""
    (tmp_path / "flight.csv").mkdir()
    with pytest.raises(ScenarioError, match=r"flight\.csv: not a regular file \(a folder\?\); "
                                            r"a recording is one \.csv or \.npz file"):
        read_recording(tmp_path / "flight.csv")
    with pytest.raises(ScenarioError, match=r"nothing\.csv: recording file not found"):
        read_recording(tmp_path / "nothing.csv")


@pytest.mark.parametrize("key, values", [("name", ("a", "b")), ("family", ("f", "f")),
                                         ("params", ("{}", '{"x": 1}'))])
def test_metadata_line_given_twice_is_refused(tmp_path, key: str, values: tuple[str, str]
                                              ) -> None:
    """A second '# name:' (family, source, params) line silently won over the first; like a
    duplicate key in a JSON or YAML mapping, it is an error naming the line."""
    extra = f"# {key}: {values[0]}\n# source: file\n# {key}: {values[1]}\n"
    with pytest.raises(ScenarioError, match=rf"rec\.csv: line 3: a second metadata line "
                                            rf"'# {key}:'"):
        read_recording(write(tmp_path, extra=extra))
