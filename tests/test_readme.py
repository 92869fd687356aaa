"""The README's recipes run as written: every code block of its "Recipes" section is executed,
each recipe in a fresh folder (bash blocks with ``bash -euo pipefail``, Python blocks with this
interpreter), and what each recipe promises is checked in the files it writes."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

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


def run_recipe(title: str, folder: Path) -> str:
    """Run the blocks of one recipe in ``folder`` (a clone's root: ``docs/`` is linked in);
    returns their standard output."""
    (folder / "docs").symlink_to(REPO / "docs")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["WASHOUT_GYM_PROGRESS"] = "lines"
    out = []
    for lang, code in recipes()[title]:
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


def test_recipe_train_and_compare(tmp_path: Path) -> None:
    from washout_gym.envs.scenarios import ScenarioLibrary

    out = run_recipe(RECIPES[0], tmp_path)
    res = tmp_path / "results" / "recipe"
    got = rows(res / "results.csv")
    heldout = ScenarioLibrary.from_config().names("heldout")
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
