"""The ``kinematics`` and ``seed-check`` subcommands (train/commands/kinematics.py,
train/commands/seed_check.py), run through ``washout_gym.train.commands.cli.main``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from washout_gym.envs.config import load_spms
from washout_gym.envs.physics.hexapod import Hexapod
from washout_gym.envs.util.units import FT
from washout_gym.train.commands.cli import main

HEX = Hexapod.from_config(load_spms())


def run_json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> object:
    rc = main(argv)
    out = capsys.readouterr().out
    assert rc == 0
    return json.loads(out)


def check_error(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 2
    assert "Traceback" not in cap.err
    assert cap.err.startswith(f"washout-gym {argv[0]}: error:")
    for n in needles:
        assert n in cap.err, cap.err
    return cap.err


def write(tmp_path: Path, text: str) -> str:
    p = tmp_path / "poses.csv"
    p.write_text(text, encoding="utf-8")
    return str(p)


def check_shape(obj: dict) -> None:
    assert set(obj) == {"legs_m", "margins_m", "limits"}
    assert len(obj["legs_m"]) == 6 and len(obj["margins_m"]) == 6
    assert set(obj["limits"]) == {"exact", "seed"}
    for m in ("exact", "seed"):
        assert set(obj["limits"][m]) == {"x", "y", "z"}
        for ax in ("x", "y", "z"):
            neg, pos = obj["limits"][m][ax]
            assert isinstance(neg, float) and isinstance(pos, float)
            assert neg <= pos


def test_kinematics_single_pose_json(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_json(capsys, ["kinematics", "--pose", "0", "0", "0", "0", "0", "0", "--json"])
    assert isinstance(out, list) and len(out) == 1
    check_shape(out[0])
    np.testing.assert_allclose(np.array(out[0]["legs_m"]) / FT, 10.60, atol=0.01)
    assert out[0]["limits"]["exact"]["y"] == pytest.approx([-4.08 * FT, 4.08 * FT])


def test_kinematics_negative_numbers_and_table(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["kinematics", "--pose", "-0.1", "0.05", "-0.2", "0.02", "-0.03", "0.1"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "pose 1" in out and "exact neg" in out and "margin [m]" in out


def test_kinematics_csv_json_matches_library(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    poses = np.array([[0, 0, 0, 0, 0, 0], [0.2, -0.1, 0.3, 0.05, -0.05, 0.1],
                      [-0.3, 0.2, -0.2, -0.05, 0.05, -0.1]])
    text = "x,y,z,phi,theta,psi\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in poses)
    out = run_json(capsys, ["kinematics", "--poses", write(tmp_path, text + "\n\n"), "--json"])
    assert isinstance(out, list) and len(out) == 3
    for obj, pose in zip(out, poses):
        check_shape(obj)
        np.testing.assert_allclose(obj["legs_m"], HEX.leg_lengths(pose[None])[0], rtol=1e-12)
        neg, pos = HEX.predict_limits(pose[None], "seed")
        assert obj["limits"]["seed"]["z"] == pytest.approx([neg[0, 2], pos[0, 2]])


def test_kinematics_pose_outside_stroke(capsys: pytest.CaptureFixture[str]) -> None:
    check_error(capsys, ["kinematics", "--pose", "0", "0", "-1.2", "0", "0", "0"],
                "--pose", "outside the stroke", "leg(s)")


@pytest.mark.parametrize(("value", "needle"), [
    ("-1e200", "y = -1e+200 m is beyond the reach of the motion base"),
    ("-1E+200", "y = -1e+200 m is beyond the reach of the motion base"),
    ("-inf", "y = '-inf' is not a finite number"),
    ("-Infinity", "y = '-Infinity' is not a finite number"),
    ("-nan", "y = '-nan' is not a finite number"),
])
def test_kinematics_pose_takes_negative_numbers_in_every_float_form(
        capsys: pytest.CaptureFixture[str], value: str, needle: str) -> None:
    """A negative number in exponent form or inf / nan reaches the pose checks (exit 2,
    naming the value); before, argparse took it for an option: "expected 6 arguments"."""
    err = check_error(capsys, ["kinematics", "--pose", "0", value, "0", "0", "0", "0"],
                      "--pose", needle)
    assert "expected 6 arguments" not in err
    out = run_json(capsys, ["kinematics", "--pose", "0", "-5e-2", "-.1", "0", "0", "-1e-2",
                            "--json"])
    assert isinstance(out, list) and len(out) == 1


def test_every_command_reads_a_negative_number_as_a_value() -> None:
    """The commands' parsers (cli.command_parser) take an argument for a negative number
    exactly when it is '-' and a form float() reads, so a float option (tune --front) gets it
    as its value; anything else starting with '-' stays an option."""
    from washout_gym.train.commands.cli import NEGATIVE_NUMBER, command_parser

    numbers = ["-1", "-1.", "-.5", "-0.5", "-1e200", "-1E-3", "-2.5e+3", "-.5e1", "-1_000",
               "-1_0.2_5e1_0", "-inf", "-INF", "-infinity", "-Infinity", "-nan", "-NaN"]
    others = ["-", "-e5", "-.", "-._5", "-1_", "-1__0", "-_1", "-1e", "-1e+", "-infi",
              "-nanx", "-h", "--json", "-1.2.3", "-0x10", "--1"]
    for arg in numbers:
        float(arg)
        assert NEGATIVE_NUMBER.match(arg), arg
    for arg in others:
        with pytest.raises(ValueError):
            float(arg)
        assert not NEGATIVE_NUMBER.match(arg), arg
    args = command_parser("tune").parse_args(["--front", "-1e-3", "-inf", "0.5"])
    assert args.front[0] == -1e-3 and args.front[1] == -np.inf and args.front[2] == 0.5


def test_kinematics_csv_row_outside_stroke(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    f = write(tmp_path, "x,y,z,phi,theta,psi\n0,0,0,0,0,0\n0,0,-1.2,0,0,0\n")
    check_error(capsys, ["kinematics", "--poses", f, "--json"], "line 3", "outside the stroke")


@pytest.mark.parametrize(("text", "needles"), [
    ("x,y,z,roll,pitch,yaw\n0,0,0,0,0,0\n", ("line 1", "header")),
    ("x,y,z,phi,theta\n0,0,0,0,0\n", ("line 1", "header")),
    ("x,y,z,phi,theta,psi\n0,0,0,0,0,0\n0,0,0,0,0\n", ("line 3", "5 columns")),
    ("x,y,z,phi,theta,psi\n0,0,abc,0,0,0\n", ("line 2", "'abc'", "not a number")),
    ("x,y,z,phi,theta,psi\n0,0,0,nan,0,0\n", ("line 2", "phi", "finite")),
    ("x,y,z,phi,theta,psi\n0,inf,0,0,0,0\n", ("line 2", "y", "finite")),
    ("", ("empty",)),
    ("x,y,z,phi,theta,psi\n", ("no poses",)),
])
def test_kinematics_bad_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str,
                            needles: tuple[str, ...]) -> None:
    check_error(capsys, ["kinematics", "--poses", write(tmp_path, text)], *needles)


def test_kinematics_nan_and_non_number_on_command_line(
        capsys: pytest.CaptureFixture[str]) -> None:
    check_error(capsys, ["kinematics", "--pose", "0", "nan", "0", "0", "0", "0", "--json"],
                "--pose", "y", "finite")
    check_error(capsys, ["kinematics", "--pose", "0", "0", "0", "0", "zero", "0"],
                "--pose", "theta", "not a number")


def test_kinematics_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    check_error(capsys, ["kinematics", "--poses", "/nonexistent/poses.csv"], "cannot read")


@pytest.mark.parametrize("pose, needle", [
    (["1e308", "0", "0", "0", "0", "0"], "x = 1e+308 m"),
    (["0", "1e200", "0", "0", "0", "0"], "y = 1e+200 m"),
    (["0", "0", "7", "0", "0", "0"], "z = 7 m"),  # above the reach, below any overflow
])
def test_kinematics_pose_beyond_reach_is_one_clear_error(
        capsys: pytest.CaptureFixture[str], pose: list[str], needle: str) -> None:
    # before: numpy's "RuntimeWarning: overflow encountered in multiply" came first, then an
    # error listing legs of inf m
    import warnings

    from washout_gym.train.diagnostics.kinematics_report import reach

    low, high = reach(HEX)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        err = check_error(capsys, ["kinematics", "--pose", *pose], "--pose", needle,
                          "beyond the reach of the motion base",
                          f"allowed: x and y in [{low[0]:.6g}, {high[0]:.6g}] m, z in "
                          f"[{low[2]:.6g}, {high[2]:.6g}] m")
    assert not [w for w in seen if issubclass(w.category, RuntimeWarning)]
    assert err.count("\n") == 1 and "inf" not in err
    # the reach is the geometry's: every pose on its boundary has a leg out of the stroke
    for k in range(3):
        for edge in (low[k], high[k]):
            p = np.zeros((1, 6))
            p[0, k] = edge
            assert not HEX.in_stroke(HEX.leg_lengths(p))[0]


def test_kinematics_csv_pose_beyond_reach(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    f = write(tmp_path, "x,y,z,phi,theta,psi\n0,0,0,0,0,0\n0,0,-1e300,0,0,0\n")
    check_error(capsys, ["kinematics", "--poses", f], "line 3", "z = -1e+300 m",
                "beyond the reach")


def test_kinematics_reads_its_pose_file_once(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    # before: the file was read twice (checked, then read again to report)
    from washout_gym.train.diagnostics import kinematics_report as kr

    opened: list[str] = []
    real = kr.iter_lines

    def counting(path, *args, **kwargs):  # type: ignore[no-untyped-def]
        opened.append(str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(kr, "iter_lines", counting)
    f = write(tmp_path, "x,y,z,phi,theta,psi\n0,0,0,0,0,0\n0.1,0,0,0,0,0\n")
    out = run_json(capsys, ["kinematics", "--poses", f, "--json"])
    assert isinstance(out, list) and len(out) == 2
    assert opened == [f]
    opened.clear()
    assert main(["kinematics", "--poses", f]) == 0
    assert "pose 2" in capsys.readouterr().out and opened == [f]


def test_checked_poses_replay_as_read_when_the_spool_spills(tmp_path: Path) -> None:
    import tempfile

    from washout_gym.train.diagnostics.kinematics_report import (
        check_pose_file,
        read_poses_csv,
        replay_pose_chunks,
    )

    rng = np.random.default_rng(1)
    poses = rng.uniform(-0.05, 0.05, size=(10, 6))
    f = write(tmp_path, "x,y,z,phi,theta,psi\n\n" + "\n".join(
        ",".join(repr(float(v)) for v in r) for r in poses) + "\n")
    with tempfile.SpooledTemporaryFile(max_size=100) as spool:  # spills to disk at once
        sizes = check_pose_file(HEX, f, spool, chunk=3)
        got = list(replay_pose_chunks(f, spool, sizes))
    assert sizes == [3, 3, 3, 1]
    want, labels = read_poses_csv(f)
    np.testing.assert_array_equal(np.concatenate([c for c, _ in got]), want)
    assert [lab for _, ls in got for lab in ls] == labels and labels[0].endswith("line 3")


def test_seed_check_json(capsys: pytest.CaptureFixture[str]) -> None:
    r = run_json(capsys, ["seed-check", "--samples", "500", "--seed", "3", "--json"])
    assert isinstance(r, dict)
    assert set(r) >= {"neutral", "travel_from_neutral", "knees", "seed_vs_exact"}
    np.testing.assert_allclose(r["neutral"]["legs_ft"], 10.60, atol=0.01)
    assert r["neutral"]["claimed_mid_stroke_ft"] == pytest.approx(11.09)
    for ax in ("x", "y", "z"):
        for side in ("neg", "pos"):
            t = r["travel_from_neutral"][ax][side]
            assert t["exact_m"] == pytest.approx(t["line_search_m"], abs=1e-8)
            s = r["seed_vs_exact"]["axes"][ax][side]
            assert s["under_count"] == 0
            assert 0.0 <= s["over_fraction"] <= 1.0
    assert r["travel_from_neutral"]["z"]["neg"]["bound_by"] == "legs"
    assert set(r["knees"]) == {"x", "y", "z", "roll", "pitch", "yaw"}
    assert r["knees"]["z"]["a_from"] == "FSAA"
    assert r["seed_vs_exact"]["samples"] == 500


def test_seed_check_text_is_deterministic(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["seed-check", "--samples", "300"]) == 0
    a = capsys.readouterr().out
    assert main(["seed-check", "--samples", "300"]) == 0
    b = capsys.readouterr().out
    assert a == b
    assert "SHORT of mid-stroke" in a and "Parabolic knees" in a


def test_seed_check_bad_samples(capsys: pytest.CaptureFixture[str]) -> None:
    check_error(capsys, ["seed-check", "--samples", "0"], "--samples")


@pytest.mark.parametrize("args, match", [
    (["--samples", "99999999999999999999"], "--samples 99999999999999999999: expected a "
                                            "positive integer up to 1000000"),
    (["--samples", "1000001"], "up to 1000000"),
    (["--seed", "-1", "--samples", "10"], "--seed -1: expected a non-negative integer")])
def test_seed_check_out_of_range_numbers(capsys: pytest.CaptureFixture[str], args: list[str],
                                         match: str) -> None:
    """A seed numpy refuses, or more poses than memory holds, is a clear error (exit 2),
    not a ValueError traceback from numpy or an allocation that exhausts the machine."""
    check_error(capsys, ["seed-check", *args], match)
