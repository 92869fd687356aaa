"""The ``washout-gym scenarios`` command."""

from __future__ import annotations

import json

import pytest

from washout_gym.envs.config import config_root
from washout_gym.train.commands.cli import main

EXAMPLE = config_root() / "recordings" / "example.csv"


def test_list_json_keys(tmp_path_factory, capsys) -> None:
    cache = str(tmp_path_factory.getbasetemp() / "sc-cache")
    assert main(["scenarios", "--cache-dir", cache, "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) > 40
    for r in rows:
        assert {"name", "family", "source", "split", "duration_s", "validation"} <= set(r)
        assert r["source"] in ("synthetic", "jsbsim", "file")
        assert r["split"] in ("train", "heldout")
    assert any(r["validation"] for r in rows)
    assert {r["source"] for r in rows} == {"synthetic", "jsbsim", "file"}


def test_show_with_plot(tmp_path, tmp_path_factory, capsys) -> None:
    cache = str(tmp_path_factory.getbasetemp() / "sc-cache")
    png = tmp_path / "p.png"
    assert main(["scenarios", "--cache-dir", cache, "show", "recording-example",
                 "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "recording-example" in out and "heldout" in out
    assert png.stat().st_size > 1000


def test_import_and_errors(tmp_path, capsys) -> None:
    assert main(["scenarios", "import", str(config_root() / "recordings" / "example.csv")]) == 0
    assert "valid recording" in capsys.readouterr().out
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,fx_m_s2\n0,1\n")
    assert main(["scenarios", "import", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "missing column" in err
    assert main(["scenarios", "show", "no-such-scenario"]) == 2
    assert "scenarios list" in capsys.readouterr().err


def test_export_round_trip(tmp_path, capsys) -> None:
    out = tmp_path / "s.csv"
    assert main(["scenarios", "--cache-dir", str(tmp_path), "export", "steps-surge-s0",
                 str(out)]) == 0
    assert main(["scenarios", "import", str(out)]) == 0
    assert "steps-surge-s0" in capsys.readouterr().out


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_export_refuses_an_existing_file_unless_overwrite(tmp_path, capsys, suffix) -> None:
    """An existing FILE (here the user's own recording) is never replaced silently: the
    export is an error naming it and --overwrite, the file keeps its bytes and no temporary
    file is left; with --overwrite it is replaced (atomically, by the same writer)."""
    from washout_gym.envs.scenarios import read_recording

    mine = tmp_path / f"my_flight{suffix}"
    mine.write_bytes(b"# name: my-own-flight\nt_s,fx_m_s2\n")  # what the user wrote
    argv = ["scenarios", "--cache-dir", str(tmp_path / "cache"), "export", "steps-surge-s0",
            str(mine)]
    # before: exit 0 and the user's file replaced by the scenario without a word
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"my_flight{suffix}" in err and "already exists" in err and "--overwrite" in err
    assert mine.read_bytes() == b"# name: my-own-flight\nt_s,fx_m_s2\n"
    assert [p.name for p in tmp_path.iterdir() if p.name != "cache"] == [mine.name]
    assert main([*argv, "--overwrite"]) == 0
    assert "steps-surge-s0 ->" in capsys.readouterr().out
    assert read_recording(mine).name == "steps-surge-s0"
    assert [p.name for p in tmp_path.iterdir() if p.name != "cache"] == [mine.name]


# --- options on either side of the action ------------------------------------------------------


def test_common_options_before_or_after_the_action(tmp_path, tmp_path_factory, capsys) -> None:
    cache = str(tmp_path_factory.getbasetemp() / "sc-cache")
    cfg = str(config_root() / "scenarios.yaml")
    before = main(["scenarios", "--config", cfg, "--cache-dir", cache, "list", "--json",
                   "--split", "heldout"])
    rows_before = json.loads(capsys.readouterr().out)
    after = main(["scenarios", "list", "--json", "--split", "heldout", "--config", cfg,
                  "--cache-dir", cache])
    rows_after = json.loads(capsys.readouterr().out)
    assert before == after == 0
    assert rows_before == rows_after and len(rows_before) > 10
    # a config given after the action is the one used (here: one holding a single recording)
    small = tmp_path / "mine.yaml"
    assert main(["scenarios", "import", str(EXAMPLE), "--into", str(small),
                 "--name", "only-one"]) == 0
    capsys.readouterr()
    assert main(["scenarios", "--config", cfg, "list", "--json", "--config", str(small)]) == 0
    assert [r["name"] for r in json.loads(capsys.readouterr().out)] == ["only-one"]


# --- scenarios import FILE --into CONFIG -------------------------------------------------------



def test_import_into_creates_then_appends_with_relative_paths(renamed_recording, tmp_path,
                                                              capsys) -> None:
    from washout_gym.envs.scenarios import ScenarioLibrary

    flights = tmp_path / "flights"
    flights.mkdir()
    a = renamed_recording(flights, "flight-a", family="gusty_approaches")
    b = renamed_recording(flights, "flight-b")
    cfg = tmp_path / "lib" / "mine.yaml"
    cfg.parent.mkdir()
    assert main(["scenarios", "import", str(a), "--into", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "created" in out and "flight-a" in out
    assert main(["scenarios", "import", str(b), "--into", str(cfg), "--split", "train"]) == 0
    assert "added to" in capsys.readouterr().out
    text = cfg.read_text()
    assert "../flights/flight-a.csv" in text and str(tmp_path) not in text
    lib = ScenarioLibrary.from_config(cfg)
    assert lib.names() == ["flight-a", "flight-b"]
    assert lib.entry("flight-a").family == "gusty_approaches"   # the file's header
    assert lib.entry("flight-b").family == "recordings"          # no header: the default
    assert lib.split_of("flight-a") == "heldout" and lib.split_of("flight-b") == "train"
    # the config works from another working directory (paths relative to the config)
    import os

    here = os.getcwd()
    try:
        os.chdir(flights)
        assert ScenarioLibrary.from_config(cfg).get("flight-b").n == 451
    finally:
        os.chdir(here)


def test_import_into_refuses_a_clash_or_a_file_already_present(renamed_recording, tmp_path,
                                                               capsys) -> None:
    a = renamed_recording(tmp_path, "flight-a")
    cfg = tmp_path / "mine.yaml"
    assert main(["scenarios", "import", str(a), "--into", str(cfg)]) == 0
    before = cfg.read_text()
    capsys.readouterr()
    assert main(["scenarios", "import", str(a), "--into", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "already in" in err and "flight-a" in err and "nothing changed" in err
    other = renamed_recording(tmp_path, "flight-a", stem="copy-of-a")
    assert main(["scenarios", "import", str(other), "--into", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "already has a scenario named 'flight-a'" in err and "--name" in err
    assert cfg.read_text() == before
    assert main(["scenarios", "import", str(other), "--into", str(cfg), "--name",
                 "flight-a2"]) == 0
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,fx_m_s2\n0,1\n")
    capsys.readouterr()
    assert main(["scenarios", "import", str(bad), "--into", str(cfg)]) == 2
    assert "missing column" in capsys.readouterr().err
    assert "bad.csv" not in cfg.read_text()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_import_into_the_shipped_layout_keeps_comments(renamed_recording, tmp_path) -> None:
    """The shipped scenarios.yaml (block list of flow mappings, comments) gets one more line
    after its last recording; everything else is kept byte for byte."""
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.scenarios.scenario_files import import_recording

    cfg = tmp_path / "scenarios.yaml"
    original = (config_root() / "scenarios.yaml").read_text()
    cfg.write_text(original)   # its recordings/example.csv now names the shipped file
    rec = renamed_recording(tmp_path, "my-flight")
    res = import_recording(rec, cfg)
    new = cfg.read_text()
    added = [line for line in new.splitlines() if line not in original.splitlines()]
    assert added == ["    - {path: my-flight.csv, split: heldout, name: my-flight}"]
    assert len(new.splitlines()) == len(original.splitlines()) + 1
    assert res.entry == {"path": "my-flight.csv", "split": "heldout", "name": "my-flight"}
    lib = ScenarioLibrary.from_config(cfg)
    assert "my-flight" in lib and "recording-example" in lib and len(lib) > 100


HEAD = "name: x\ndescription: d\nlibrary_seed: 0\nsynthetic_dt_s: 0.01\n"


@pytest.mark.parametrize("text", [
    HEAD + "aircraft: {}\nfamilies: {}\n",
    HEAD + "recordings:\naircraft: {}\nfamilies: {}\n",
    HEAD + "recordings:\n  min_duration_s: 20.0\n"
    "aircraft: {}\nfamilies: {}\n",
    HEAD + "recordings:\n  min_duration_s: 20.0\n"
    "  files:\naircraft: {}\nfamilies: {}\n",
    HEAD + "recordings:\n  files: []  # none yet\n"
    "aircraft: {}\nfamilies: {}\n",
    HEAD + "recordings: {min_duration_s: 20.0}\n"
    "aircraft: {}\nfamilies: {}",
    HEAD + "recordings:\n  files:\n"
    "  - path: old.csv   # block mapping item\n    split: train\n  # trailing comment\n"
    "aircraft: {}\nfamilies: {}\n",
    HEAD + "recordings:\n  files: [{path: old.csv,"
    " split: train}]\naircraft: {}\nfamilies: {}\n",
])
def test_import_into_every_config_shape(renamed_recording, tmp_path, text: str) -> None:
    """The entry lands in recordings.files whatever the config's layout (added where
    missing), comments kept; through the command when the config loads before."""
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.scenarios.scenario_files import add_files_entry, import_recording

    renamed_recording(tmp_path, "old")
    cfg = tmp_path / "c.yaml"
    new = renamed_recording(tmp_path, "new-one", family="mine")
    entry = {"path": "new-one.csv", "split": "validation", "name": "new-one"}
    cfg.write_text(text)
    try:
        ScenarioLibrary.from_config(cfg)
        loads = True
    except Exception:   # noqa: BLE001 - a config the library refuses as it stands
        loads = False
    if loads:
        import_recording(new, cfg, split="validation")
    else:
        cfg.write_text(add_files_entry(text, entry))
    lib = ScenarioLibrary.from_config(cfg)
    assert "new-one" in lib and lib.split_of("new-one") == "validation"
    assert lib.entry("new-one").family == "mine"
    assert ("old" in lib) == ("old.csv" in text)
    for comment in ("# none yet", "# block mapping item", "# trailing comment"):
        assert (comment in cfg.read_text()) == (comment in text)


CRLF_CONFIG = (HEAD.replace("description: d", "description: d   # my own comment")
               + "recordings:\n  files:\n    - {path: old.csv, split: train}\n"
               "aircraft: {}\nfamilies: {}\n")


@pytest.mark.parametrize("newline", ["\r\n", "\n"])
@pytest.mark.parametrize("bom", [b"", b"\xef\xbb\xbf"])
def test_import_into_keeps_the_line_ends_and_the_bom(renamed_recording, tmp_path, capsys,
                                                     newline: str, bom: bytes) -> None:
    """The config keeps its own line ends (CRLF stays CRLF, LF stays LF) and byte-order mark:
    every byte as it was, one line added in the file's own line end."""
    renamed_recording(tmp_path, "old")
    new = renamed_recording(tmp_path, "new-one")
    cfg = tmp_path / "mine.yaml"
    cfg.write_bytes(bom + CRLF_CONFIG.replace("\n", newline).encode("utf-8"))
    assert main(["scenarios", "import", str(new), "--into", str(cfg)]) == 0
    assert "added to" in capsys.readouterr().out
    added = "    - {path: new-one.csv, split: heldout, name: new-one}\n"
    expected = CRLF_CONFIG.replace("split: train}\n", "split: train}\n" + added)
    # before: a CRLF config came back with every line end LF
    assert cfg.read_bytes() == bom + expected.replace("\n", newline).encode("utf-8")
