"""``washout-gym evaluate --recordings FILE ...``: each file one episode, its family from its
``# family:`` header, the same results files as a split, combinable with --split/--scenarios."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from washout_gym.envs.config import config_root
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.train.commands.cli import main
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.evaluation.splits import select_scenarios

EXAMPLE = config_root() / "recordings" / "example.csv"
REPO = Path(__file__).resolve().parents[1]
TUNED = REPO / "docs" / "results" / "agents" / "tuned.json"




def rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "results.csv").open() as fh:
        return list(csv.DictReader(fh))


def test_one_row_per_agent_with_the_files_own_family(renamed_recording, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    mine = renamed_recording(tmp_path, "my-flight", family="gusty_turns")
    plain = renamed_recording(tmp_path, "other-flight", family=None)
    out = tmp_path / "eval"
    rc = main(["evaluate", "--agents", "reference", f"tuned:{TUNED}", "--recordings",
               str(mine), str(plain), "--output", str(out), "--no-progress"])
    text = capsys.readouterr().out
    assert rc == 0, text
    got = rows(out)
    assert [(r["agent"], r["scenario"], r["family"]) for r in got] == [
        ("reference", "my-flight", "gusty_turns"), ("reference", "other-flight", "recordings"),
        ("tuned", "my-flight", "gusty_turns"), ("tuned", "other-flight", "recordings")]
    assert all(float(r["perceived_error_rms"]) > 0 for r in got)
    # the two files are the same flight: the numbers agree, whatever the name
    assert got[0]["perceived_error_rms"] == got[1]["perceived_error_rms"]
    report = (out / "report.md").read_text()
    assert "recordings" in report and "| tuned |" in report and "gusty_turns" in report
    for png in ("cues.png", "legs.png", "params_tuned.png"):
        assert (out / png).stat().st_size > 1000
    meta = json.loads((out / "meta.json").read_text())
    assert meta["split"] == "recordings" and meta["n_scenarios"] == 2
    assert "--recordings" in meta["command"]
    # the library written beside the results: paths relative to it, the files' families
    lib = ScenarioLibrary.from_config(out / "scenarios.yaml")
    assert lib.entry("my-flight").family == "gusty_turns"
    assert str(tmp_path) not in (out / "scenarios.yaml").read_text()


def test_recordings_combine_with_a_split_and_names(renamed_recording, tmp_path: Path) -> None:
    mine = renamed_recording(tmp_path, "my-flight", family="mine")
    sel = select_scenarios(EnvSpec("env/spms.yaml"), split="validation",
                           scenarios=["steps-surge-s0", "pulses-roll-s1"],
                           recordings=[mine, EXAMPLE], output=tmp_path / "o")
    lib = ScenarioLibrary.from_config()
    val = lib.names("validation")
    assert sel.names[:len(val)] == val
    # a name of the split given again is flown once; the shipped example recording is the
    # library's own entry (not a clash)
    assert sel.names[len(val):] == ["steps-surge-s0", "my-flight", "recording-example"]
    assert sel.label == "validation+explicit+recordings"
    assert sel.families["my-flight"] == "mine"
    assert sel.families["recording-example"] == "recordings"
    cfg = sel.spec.build(scenarios={"names": sel.names})
    assert set(cfg.scenario_names) == set(sel.names)


def test_an_npz_recording_counts_like_a_csv(renamed_recording, tmp_path: Path) -> None:
    from washout_gym.envs.scenarios import read_recording

    sc = read_recording(renamed_recording(tmp_path, "as-npz", family="npz_family"))
    npz = sc.to_npz(tmp_path / "flight.npz")
    sel = select_scenarios(EnvSpec("env/spms.yaml"), recordings=[npz], output=tmp_path / "o")
    assert sel.names == ["as-npz"] and sel.families == {"as-npz": "npz_family"}
    lib = ScenarioLibrary.from_config(sel.recordings_config)
    assert lib.get("as-npz").identical(sc)


def test_default_is_the_heldout_split(tmp_path: Path) -> None:
    sel = select_scenarios(EnvSpec("env/spms.yaml"), output=tmp_path)
    assert sel.label == "heldout" and sel.names == ScenarioLibrary.from_config().names("heldout")
    assert sel.recordings_config is None and not (tmp_path / "scenarios.yaml").exists()


@pytest.mark.parametrize("case", ["clash", "twice", "invalid", "missing"])
def test_bad_recordings_are_clear_errors(renamed_recording, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str], case: str) -> None:
    if case == "clash":
        files = [renamed_recording(tmp_path, "steps-surge-s0", family=None, stem="mine")]
        needles = ["'steps-surge-s0'", "already has", "# name:"]
    elif case == "twice":
        files = [renamed_recording(tmp_path, "same", family=None, stem="a"),
                 renamed_recording(tmp_path, "same", family=None, stem="b")]
        needles = ["a.csv", "b.csv", "both named 'same'"]
    elif case == "invalid":
        bad = tmp_path / "bad.csv"
        bad.write_text("t_s,fx_m_s2\n0,1\n")
        files = [bad]
        needles = ["bad.csv", "missing column"]
    else:
        files = [tmp_path / "nowhere.csv"]
        needles = ["nowhere.csv", "not found"]
    out = tmp_path / "eval"
    rc = main(["evaluate", "--agents", "reference", "--recordings", *map(str, files),
               "--output", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    for n in needles:
        assert n in err, err
    assert not (out / "results.csv").exists()
