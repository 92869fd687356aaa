"""Issue 17, class 3: resource bounds a file could lift itself, and cost that grew faster than
the data. A tiny recording whose ``# params`` widen its own plausibility allowances cannot make
washout-gym resample it to 10^8 samples; a pose file is reported in chunks (memory flat)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from washout_gym.envs.scenarios import read_recording
from washout_gym.envs.util.errors import InputError, ScenarioError
from washout_gym.envs.util.reading import read_limits

HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s"
LIFT = json.dumps({"plausibility": {"dt_s": [1e-4, 1e7], "duration_s": 1e9}})


def _lifting_recording(tmp_path: Path) -> Path:
    """The issue's probe: a few hundred bytes, 3 samples 5*10^5 s apart, allowed by its own
    params."""
    p = tmp_path / "lift.csv"
    p.write_text(f"# params: {LIFT}\n{HEADER}\n" + "".join(
        f"{i * 5e5:g},0.1,0,-9.81,0,0,0\n" for i in range(3)), encoding="utf-8")
    assert p.stat().st_size < 300
    return p


def test_resources_params_allowances_never_lift_the_samples_limit(tmp_path: Path) -> None:
    sc = read_recording(_lifting_recording(tmp_path))  # plausible by its own allowance
    with pytest.raises(ScenarioError, match=r"10000000\d samples, more than the 10000000 "
                                            r"allowed \(limit 'samples'.*never raise it"):
        sc.resample(0.01)


def test_resources_env_refuses_the_lifting_recording_before_allocating(tmp_path: Path) -> None:
    import gymnasium as gym

    import washout_gym.envs  # noqa: F401 - registers the ids
    from washout_gym.train.scenarios.scenario_files import import_recording

    lib = tmp_path / "lib.yaml"
    import_recording(_lifting_recording(tmp_path), lib, split="train")
    with pytest.raises(ScenarioError, match="limit 'samples'"):
        gym.make("washout_gym.envs:SPMSWashout-v0",
                 scenarios={"config": str(lib), "names": ["lift"]})
    assert not any(p.stat().st_size > 10**7 for p in tmp_path.rglob("*") if p.is_file())


def test_resources_the_user_can_raise_the_samples_limit(tmp_path: Path) -> None:
    sc = read_recording(_lifting_recording(tmp_path))
    with read_limits(samples=10):  # and lower it: the limit is the user's, either way
        with pytest.raises(ScenarioError, match="more than the 10 allowed"):
            sc.resample(1e5)
    with read_limits(samples=20):
        assert sc.resample(1e5).n == 11


def _pose_file(path: Path, n: int) -> Path:
    rng = np.random.default_rng(0)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("x,y,z,phi,theta,psi\n")
        for r in rng.uniform(-0.02, 0.02, size=(n, 6)):
            fh.write(",".join(f"{v:.4f}" for v in r) + "\n")
    return path


def test_resources_pose_file_is_read_in_chunks(tmp_path: Path) -> None:
    from washout_gym.train.diagnostics.kinematics_report import iter_pose_chunks

    p = _pose_file(tmp_path / "poses.csv", 1000)
    chunks = list(iter_pose_chunks(p, chunk=128))
    assert max(len(c) for c, _ in chunks) == 128
    assert sum(len(c) for c, _ in chunks) == 1000
    assert chunks[-1][1][-1] == 1001  # line numbers of the file


def test_resources_kinematics_poses_streams_and_prints_nothing_on_a_late_error(
        tmp_path: Path) -> None:
    p = _pose_file(tmp_path / "poses.csv", 5000)
    with open(p, "a", encoding="utf-8") as fh:
        fh.write("5,0,0,0,0,0\n")  # out of stroke, far past the first chunk
    out = subprocess.run([sys.executable, "-m", "washout_gym.train.commands.cli", "kinematics",
                          "--poses", str(p), "--json"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stdout == ""  # everything checked before anything is printed
    assert "line 5002" in out.stderr and "outside the stroke" in out.stderr


def test_resources_kinematics_poses_json_is_one_list(tmp_path: Path) -> None:
    from washout_gym.train.diagnostics.kinematics_report import CHUNK_POSES

    p = _pose_file(tmp_path / "poses.csv", CHUNK_POSES + 3)
    out = subprocess.run([sys.executable, "-m", "washout_gym.train.commands.cli", "kinematics",
                          "--poses", str(p), "--json"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = json.loads(out.stdout)
    assert len(rows) == CHUNK_POSES + 3 and set(rows[0]) == {"legs_m", "margins_m", "limits"}


def test_resources_plot_traces_do_not_grow_with_the_episode() -> None:
    from washout_gym.train.evaluation.evaluation import PLOT_POINTS, Trace

    n = 3 * PLOT_POINTS + 7
    z1, z3 = np.zeros(n), np.zeros((n, 3))
    tr = Trace("s", "a", np.arange(n) * 0.01, z3, z3, z3, z3, np.zeros((n, 6)),
               np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 20)),
               z1 > 0, z1 > 0, z1 > 0)
    thin = tr.thinned(PLOT_POINTS)
    assert thin.t.size <= PLOT_POINTS and thin.params.shape == (thin.t.size, 20)
    assert thin.t[1] - thin.t[0] == pytest.approx(0.04)


def test_resources_kinematics_missing_header_is_an_input_error(tmp_path: Path) -> None:
    from washout_gym.train.diagnostics.kinematics_report import read_poses_csv

    p = tmp_path / "empty.csv"
    p.write_text("\n\n", encoding="utf-8")
    with pytest.raises(InputError, match="empty file"):
        read_poses_csv(p)


def test_resources_params_allowances_never_lift_the_limit_of_a_jittered_time_base(
        tmp_path: Path) -> None:
    # 100 samples 0.01 s apart, then one 10^6 s later, allowed by the file's own params: a
    # regular grid at the median step would hold 10^8 samples
    lift = json.dumps({"plausibility": {"gap_s": 1e9, "duration_s": 1e9, "dt_s": [1e-4, 1e7]}})
    p = tmp_path / "gappy.csv"
    rows = [f"{i * 0.01:.2f},0.1,0,-9.81,0,0,0\n" for i in range(100)]
    rows.append("1000000,0.1,0,-9.81,0,0,0\n")
    p.write_text(f"# params: {lift}\n{HEADER}\n" + "".join(rows), encoding="utf-8")
    assert p.stat().st_size < 4000
    with pytest.raises(ScenarioError, match=r"gappy.csv: the regular time base .* samples, "
                                            r"more than the 10000000 allowed \(limit "
                                            r"'samples'.*never raise it"):
        read_recording(p)
