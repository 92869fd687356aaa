"""The README's recipes run as written: every code block of its "Recipes" section is executed,
each recipe in a fresh folder (bash blocks with ``bash -euo pipefail``, Python blocks with this
interpreter), and what each recipe promises is checked in the files it writes.

The first recipe (tune, train, evaluate on the whole held-out split) runs as written in the
slow suite (``make test-slow``); the default suite runs it with :data:`SHORT`'s budgets (the
same commands, the same checks, three held-out scenarios)."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
RECIPES = ("Train and compare on the shipped library", "Evaluate a tuned set on my own flight",
           "Use the environment from another RL library")
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def recipes() -> dict[str, list[tuple[str, str]]]:
    """Recipe title -> [(language, code)] of the README's "## Recipes" section."""
    text = README.read_text(encoding="utf-8")
    section = text.split("\n## Recipes\n", 1)[1].split("\n## ", 1)[0]
    out: dict[str, list[tuple[str, str]]] = {}
    for part in section.split("\n### ")[1:]:
        title, _, body = part.partition("\n")
        out[title.strip()] = FENCE.findall(body)
    return out


def test_the_readme_has_the_three_recipes() -> None:
    found = recipes()
    assert tuple(found) == RECIPES
    for title, blocks in found.items():
        assert blocks and all(lang in ("bash", "python") for lang, _ in blocks), title


SHORT_SCENARIOS = ("fighter-turn-s0", "omct-surge-k+0", "multisine-lateral-s0")
"""Held-out scenarios the short version evaluates (checked to be held-out below)."""

SHORT = (("--budget 16", "--budget 4"),
         ("--split heldout", "--scenarios " + " ".join(SHORT_SCENARIOS)))
"""The short version's substitutions in the first recipe's commands. The recipe's 4,096
training steps are one PPO rollout of train/ppo_demo.yaml, the least it trains (a shorter
total is refused; 512 trained the same 4,096 steps before it was)."""


def run_recipe(title: str, folder: Path, short: bool = False) -> str:
    """Run the blocks of one recipe in ``folder`` (a clone's root: ``docs/`` is linked in);
    returns their standard output. ``short``: with the :data:`SHORT` substitutions (each must
    apply)."""
    (folder / "docs").symlink_to(REPO / "docs")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["WASHOUT_GYM_PROGRESS"] = "lines"
    out = []
    for lang, code in recipes()[title]:
        for old, new in SHORT if short else ():
            assert old in code, f"the short version's {old!r} is not in the recipe any more"
            code = code.replace(old, new)
        argv = ["bash", "-euo", "pipefail", "-c", code] if lang == "bash" else \
            [sys.executable, "-c", code]
        proc = subprocess.run(argv, cwd=folder, env=env, capture_output=True, text=True,
                              timeout=600, check=False)
        assert proc.returncode == 0, f"{title} ({lang}):\n{proc.stdout}\n{proc.stderr}"
        assert "\r" not in proc.stderr            # progress in a log: whole lines
        out.append(proc.stdout)
    return "\n".join(out)


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("length", ["short", pytest.param("as_written", marks=pytest.mark.slow)])
def test_recipe_train_and_compare(tmp_path: Path, length: str) -> None:
    from washout_gym.envs.scenarios import ScenarioLibrary

    short = length == "short"
    out = run_recipe(RECIPES[0], tmp_path, short=short)
    res = tmp_path / "results" / "recipe"
    got = rows(res / "results.csv")
    heldout = ScenarioLibrary.from_config().names("heldout")
    if short:
        assert set(SHORT_SCENARIOS) <= set(heldout)
        heldout = list(SHORT_SCENARIOS)
    assert {r["agent"] for r in got} == {"reference", "tuned", "ppo"}
    assert len(got) == 3 * len(heldout)
    assert (tmp_path / "runs" / "recipe" / "ppo" / "best.zip").is_file()
    for f in ("report.md", "cues.png", "legs.png", "params_tuned.png", "params_ppo.png"):
        assert (res / f).is_file(), f
    assert "| **ppo** | learned |" in out


def test_recipe_my_own_flight(tmp_path: Path) -> None:
    from washout_gym.envs.scenarios import ScenarioLibrary

    out = run_recipe(RECIPES[1], tmp_path)
    assert "my_flight.csv: valid recording" in out
    for folder in ("my_flight", "my_library"):
        got = rows(tmp_path / "results" / folder / "results.csv")
        assert [(r["agent"], r["scenario"], r["family"]) for r in got] == [
            ("reference", "my-flight", "c172_turbulence"),
            ("tuned", "my-flight", "c172_turbulence")], folder
    lib = ScenarioLibrary.from_config(tmp_path / "my_scenarios.yaml")
    assert lib.names("heldout") == ["my-flight"]
    assert lib.entry("my-flight").family == "c172_turbulence"


def test_recipe_another_library(tmp_path: Path) -> None:
    out = run_recipe(RECIPES[2], tmp_path)
    rms = float(re.search(r"perceived error RMS (\S+)", out).group(1))  # type: ignore[union-attr]
    assert 0.0 < rms < 10.0
    assert "(64, " in out and out.rstrip().endswith("True")
