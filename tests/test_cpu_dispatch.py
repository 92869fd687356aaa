"""The suite sees what other machines see: the golden and seeded-replay tests once more under
numpy's baseline dispatch.

numpy compiles its SIMD kernels (exp, log, sin, ... in ``numpy._core``) for several CPU
feature levels and picks one at run time (``__cpu_dispatch__``: X86_V3 = AVX2/FMA3, X86_V4 and
the AVX512_* groups on x86-64; ASIMD variants on ARM). The levels agree to within an ulp, not
bit for bit, so a test that compares such a value exactly passes on a machine like the one that
wrote the expected value and fails on another. Here the same tests run in a subprocess with
``NPY_DISABLE_CPU_FEATURES`` set to every dispatch level this machine has beyond numpy's
baseline: a CPU-dependent assertion then fails on this machine too, not only on a newcomer's.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# What a different CPU must reproduce: the stored golden trajectories (across machines; every
# core case, which is where the parameter schedule goes through numpy's exp/log, and one case
# of each other kind per base), and the seeded replays (within one process, under whichever
# kernels numpy picked).
GOLDEN = "tests/test_golden.py::test_"
TESTS = [
    GOLDEN + "core_with_parameter_schedule_reproduces_the_golden_run",
    GOLDEN + "vector_env_reproduces_the_golden_run[spms_exact_guard]",
    GOLDEN + "vector_env_reproduces_the_golden_run[fsaa_noguard]",
    GOLDEN + "single_env_reproduces_the_golden_run[spms_exact_guard]",
    "tests/test_env.py::test_seeded_replay_is_bit_for_bit",
    "tests/test_core.py::test_simulate_with_a_schedule_replays_an_episode_bit_for_bit",
    "tests/test_evaluate.py::test_replay_reproduces_the_env_exactly",
    "tests/test_scenarios_synthetic.py::test_same_seed_same_scenario_bit_for_bit",
]


def dispatched_beyond_baseline() -> list[str]:
    """numpy's dispatch targets this CPU has (beyond the baseline it was built for)."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:                                     # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f, False)]


def test_baseline_dispatch_disables_the_machines_extra_kernels() -> None:
    """The mechanism itself: with the variable set, numpy reports those targets as off (so
    the subprocess below really runs the baseline kernels)."""
    extra = dispatched_beyond_baseline()
    if not extra:
        pytest.skip("this CPU runs numpy's baseline kernels already")
    code = ("from numpy._core._multiarray_umath import __cpu_features__ as f; "
            f"print(any(f[k] for k in {extra!r}))")
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(extra)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_golden_and_replays_hold_under_numpys_baseline_dispatch() -> None:
    extra = dispatched_beyond_baseline()
    if not extra:
        pytest.skip("this CPU runs numpy's baseline kernels already: the suite itself is the "
                    "baseline run")
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(extra)}
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                          *TESTS], cwd=ROOT, env=env, capture_output=True, text=True)
    assert out.returncode == 0, (f"under NPY_DISABLE_CPU_FEATURES={' '.join(extra)!r}:\n"
                                 + out.stdout[-4000:] + out.stderr[-2000:])

