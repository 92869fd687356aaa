"""Errors for a file another command makes: they name the key or option, the file, where it
was looked for and the command that makes it; ``train --reference`` works from any directory."""

from __future__ import annotations

from pathlib import Path

import pytest

from washout_gym.train.commands.cli import main
from washout_gym.train.common import prerequisites as pre
from washout_gym.train.learning.training import read_train_config

REPO = Path(__file__).resolve().parents[1]
AGENT = REPO / "docs" / "results" / "agents" / "tuned.json"


@pytest.fixture()
def tuned_folder(tmp_path: Path) -> Path:
    """A tuner folder (best.json + washout.yaml) made from the committed tuned set."""
    folder = tmp_path / "tuned"
    folder.mkdir()
    (folder / "best.json").write_bytes(AGENT.read_bytes())
    assert main(["tune", "--export-washout", str(folder / "best.json")]) == 0
    return folder


def error_of(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith(f"washout-gym {argv[0]}: error:") and "Traceback" not in err
    return err


def test_residual_config_without_a_tuned_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)   # a directory without runs/
    err = error_of(capsys, ["train", "--config", "train/ppo_residual.yaml"])
    for needle in ("ppo_residual.yaml: key 'env.reference_from_tuning'",
                   "`washout-gym tune --config tune/spms.yaml`", "washout-gym experiment",
                   "--reference", "env.overrides.reference"):
        assert needle in err, err
    assert not (tmp_path / "runs").exists()


def test_missing_reference_names_the_key_and_the_command(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A config whose ``env.overrides.reference`` names a tuned set that is not there."""
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "residual.yaml"
    import yaml

    data = yaml.safe_load((REPO / "configs" / "train" / "ppo_residual.yaml").read_text())
    data["env"] = {"config": "pkg:env/spms.yaml",
                   "overrides": {"reference": "runs/experiment/tuned/washout.yaml"}}
    cfg.write_text(yaml.safe_dump(data))
    err = error_of(capsys, ["train", "--config", str(cfg)])
    for needle in ("key 'env.overrides.reference'", "'runs/experiment/tuned/washout.yaml'",
                   "washout-gym tune --config tune/spms.yaml"):
        assert needle in err, err
    assert not (tmp_path / "runs").exists()


def test_reference_option_from_any_directory(tmp_path: Path, tuned_folder: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """``--reference`` takes a washout.yaml, a best.json or a tuner folder; the config then
    holds the absolute path, so it reads the same from anywhere."""
    monkeypatch.chdir(tmp_path)
    TUNED = tuned_folder
    want = (TUNED / "washout.yaml").resolve()
    for given in (TUNED / "washout.yaml", TUNED / "best.json", TUNED):
        ref = pre.tuned_washout_file(given)
        assert ref == want
        cfg = read_train_config("train/ppo_residual.yaml", reference=str(ref),
                                output=str(tmp_path / "run"))
        assert cfg.env.overrides["reference"] == str(want)
        assert cfg.env.build().reference.name == "tuned-static"
    with pytest.raises(pre.MissingPrerequisite, match="--export-washout"):
        pre.tuned_washout_file(REPO / "docs" / "results" / "agents")
    with pytest.raises(pre.MissingPrerequisite, match="does not exist.*washout-gym tune"):
        pre.tuned_washout_file(tmp_path / "nothing.yaml")


def test_the_command_that_makes_a_file() -> None:
    assert pre.tune_command_for("runs/tune/spms/best.json") == \
        "washout-gym tune --config tune/spms.yaml"
    assert pre.tune_command_for("./runs/demo/tuned/washout.yaml") == \
        "washout-gym tune --config tune/demo.yaml"
    assert pre.tune_command_for("elsewhere/t/washout.yaml") == \
        "washout-gym tune --config tune/spms.yaml --output elsewhere/t"
    assert pre.train_command_for("runs/train/sac") == "washout-gym train --config train/sac.yaml"
    assert pre.train_command_for("my/run") == \
        "washout-gym train --config train/ppo.yaml --output my/run"


def test_missing_agent_files_name_their_command(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    err = error_of(capsys, ["evaluate", "--agents", "reference",
                            "tuned:runs/tune/spms/best.json"])
    assert "agent 'tuned:runs/tune/spms/best.json'" in err
    assert "`washout-gym tune --config tune/spms.yaml`" in err
    err = error_of(capsys, ["evaluate", "--agents", "sac:runs/train/sac/best.zip"])
    assert "a SAC run folder" in err and "`washout-gym train --config train/sac.yaml`" in err
    assert not (tmp_path / "results").exists()


def test_resume_without_a_checkpoint(tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    err = error_of(capsys, ["train", "--config", "train/ppo.yaml", "--output", str(run),
                            "--resume"])
    assert f"no checkpoint '{run / 'last.zip'}'" in err
    assert f"`washout-gym train --config train/ppo.yaml --output {run}` (without --resume)" \
        in err
