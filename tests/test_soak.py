"""The soak benchmark (docs/soak.md). The full run is marked ``soak`` (outside the default
run: ``make soak`` or ``pytest -m soak``); a short smoke run of the same command is in the
default run so that the command itself stays working."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from washout_gym.train.commands.cli import main
from washout_gym.train.diagnostics import soak as soak_mod

SOAK_STEPS = int(os.environ.get("WASHOUT_SOAK_STEPS", "1000000"))


@pytest.mark.soak
def test_soak_default_limiter_never_leaves_the_stroke() -> None:
    """>= 10^6 physics steps, random actions, random scenarios, exact method + stroke guard:
    zero stroke violations, no non-finite value, resident memory flat."""
    r = soak_mod.soak("exact+guard", SOAK_STEPS, 64, seed=0,
                      scenarios={"split": "all", "names": []}, progress=False)
    print(soak_mod.format_table([r]))
    assert r.physics_steps >= SOAK_STEPS
    assert r.stroke_violations == 0 and r.stroke_violations_independent == 0
    assert r.non_finite == 0
    assert r.guard_activations > 0  # the guard did work: random actions push the base hard
    assert r.rss_growth_mb < 50.0


@pytest.mark.soak
def test_soak_without_guard_measures_both_limit_methods() -> None:
    rows = [soak_mod.soak(c, SOAK_STEPS // 4, 64, seed=0,
                          scenarios={"split": "all", "names": []}, progress=False)
            for c in ("exact-noguard", "seed-noguard")]
    print(soak_mod.format_table(rows))
    for r in rows:
        assert r.guard_activations == 0 and r.non_finite == 0
        # the limiter's own count and the independent inverse-kinematics check agree
        assert r.stroke_violations == r.stroke_violations_independent


def test_soak_command_smoke(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "soak.json"
    rc = main(["soak", "--physics-steps", "4000", "--envs", "8", "--scenarios",
               "steps-surge-s0", "sines-roll-s0", "--output", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "PASS: exact+guard: zero stroke violations" in text
    data = json.loads(out.read_text())
    assert [r["config"] for r in data["results"]] == list(soak_mod.CONFIGS)
    assert all(r["physics_steps"] >= 4000 and r["non_finite"] == 0 for r in data["results"])
    assert data["results"][0]["stroke_violations"] == 0
