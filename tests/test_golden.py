"""The golden trajectories (``tests/golden_cases.py``): the current code reproduces what the
physics and the environments did before the compiled-step rewrite, on both bases, both limit
methods, guard on and off, random actions, single and vector env, and the core with a
parameter schedule.

What is compared how (the golden file was written on one machine; numpy picks its exp/log/sin
kernels by CPU feature at run time, so a value that went through them can differ in the last
bit on another CPU, see ``tests/test_cpu_dispatch.py``):

- bit for bit: what no transcendental touches -- flags and counts (guard, envelope hits,
  violations, terminated / truncated, clipped actions), integer arrays, and the inputs;
- to 1e-12 relative (of each array's largest magnitude): every float64 result (the action ->
  parameter mapping is exp/log in numpy; the physics is compiled, with sin/cos/sqrt);
- to one float32 ulp: the observations (float32 roundings of such float64 values).

The observation is compared without the block that replaced the old "scenario progress" entry
(the cue features, which the golden runs predate).
"""

from __future__ import annotations

from pathlib import Path

import golden_cases as G
import numpy as np
import pytest

from washout_gym.envs.cue_features import N_FEATURES
from washout_gym.envs.observation import BLOCKS


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(G.DATA) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def scenario_config(golden: dict[str, np.ndarray], tmp_path_factory: pytest.TempPathFactory
                    ) -> Path:
    return G.write_scenario_config(tmp_path_factory.mktemp("golden"), golden["input/f"],
                                   golden["input/w"])


def assert_close_1e12(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """``got`` equals ``want`` to 1e-12 relative of ``want``'s largest finite magnitude."""
    scale = float(np.max(np.abs(want[np.isfinite(want)]), initial=0.0))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale, err_msg=what)


def _compare(prefix: str, got: dict[str, np.ndarray], golden: dict[str, np.ndarray]) -> None:
    want = {k[len(prefix):]: v for k, v in golden.items() if k.startswith(prefix)}
    assert sorted(got) == sorted(want), f"{prefix}: arrays differ in name"
    for k, w in want.items():
        g = np.asarray(got[k])
        if k == "obs":       # the last block: then "scenario progress", now the cue features
            assert BLOCKS[-1].signal == "cue_features"
            g, w = g[..., :-N_FEATURES], w[..., :-1]
        assert g.shape == w.shape, f"{prefix}{k}: shape {g.shape} != {w.shape}"
        if w.dtype == np.float64:
            assert_close_1e12(g, w, f"{prefix}{k}")
        elif w.dtype == np.float32:
            assert g.dtype == np.float32, f"{prefix}{k}: dtype {g.dtype}"
            np.testing.assert_array_max_ulp(g, w, maxulp=1)
        else:
            np.testing.assert_array_equal(g.astype(w.dtype), w, err_msg=f"{prefix}{k}")


@pytest.mark.parametrize("case", list(G.CASES))
def test_vector_env_reproduces_the_golden_run(case: str, golden: dict, scenario_config: Path
                                              ) -> None:
    """Observations, rewards and end flags of every step, and every info value but two kinds
    the old code got wrong by aliasing: a member's ``error_rms_*`` at the step its episode
    ended (the returned arrays were the env's own ``last_error``, which the next step's reset
    zeroed), and the info of the step in which a member is autoreset (the carried-through
    step's; now a fresh episode's, see the vector env)."""
    got = G.run_vector(case, scenario_config)
    ended = golden[f"vec/{case}/terminated"] | golden[f"vec/{case}/truncated"]
    resetting = np.zeros_like(ended)
    resetting[1:] = ended[:-1]
    for k in [k for k in got if k.startswith("info.")]:
        assert not got[k][resetting].any() or k == "info.min_margin_m", k
        skip = resetting | ended if k.startswith("info.error_rms_") else resetting
        want = golden[f"vec/{case}/{k}"].copy()
        if k.startswith("info.error_rms_"):
            assert not want[ended].any(), k          # what the aliasing did
        want[skip] = got[k][skip]
        golden = {**golden, f"vec/{case}/{k}": want}
    _compare(f"vec/{case}/", got, golden)


@pytest.mark.parametrize("case", list(G.SINGLE))
def test_single_env_reproduces_the_golden_run(case: str, golden: dict, scenario_config: Path
                                              ) -> None:
    _compare(f"single/{case}/", G.run_single(case, scenario_config), golden)


@pytest.mark.parametrize("case", list(G.CORE))
def test_core_with_parameter_schedule_reproduces_the_golden_run(case: str, golden: dict,
                                                                scenario_config: Path) -> None:
    """The schedule (actions mapped to parameters by numpy's exp/log) to 1e-12; the core is
    then flown on the stored schedule, so its histories compare the physics alone."""
    schedule = G.core_schedule(case, scenario_config)
    want = golden[f"core/{case}/schedule"]
    assert_close_1e12(schedule, want, f"core/{case}/schedule")
    got = G.run_core(case, scenario_config, golden["input/f"], golden["input/w"], want)
    _compare(f"core/{case}/", {**got, "schedule": schedule}, golden)


def test_the_golden_cases_exercise_the_guard_violations_and_autoreset(golden: dict) -> None:
    """The stored runs are not trivial: the guard acts with it on, legs leave the stroke
    without it, episodes terminate and truncate, actions get clipped."""
    assert golden["vec/spms_exact_guard/info.guard_activations"].sum() > 0
    assert golden["vec/fsaa_guard/info.guard_activations"].sum() > 0
    assert golden["vec/spms_seed_noguard/info.stroke_violations"].sum() > 0
    assert golden["vec/fsaa_noguard/terminated"].any()
    assert golden["vec/spms_exact_guard/truncated"].any()
    assert golden["single/spms_exact_guard/info.clipped_actions"].sum() > 0
    assert golden["core/spms_exact_guard/guard"].any()
    assert golden["core/spms_seed_noguard/violation"].any()
