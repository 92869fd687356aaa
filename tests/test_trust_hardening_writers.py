"""Issue 17, class 5: ``scenarios import --into`` and concurrent writers. An importer must never
write into the installed package (``pkg:`` names, its configs folder), must not silently
replace a read-only file or a symbolic link, and concurrent importers into one config must not
lose entries; two evaluations into one results folder must not interleave. A command that
fails after taking its output folder's lock leaves nothing that lock created, and an export
without --overwrite never replaces a file that appeared after its check."""

from __future__ import annotations

import multiprocessing
import os
import stat
from pathlib import Path
from typing import Any

import pytest
import yaml
from folder_holder import folder_held

from washout_gym.envs.config import config_root
from washout_gym.envs.util.errors import InputError, ScenarioError
from washout_gym.envs.util.io import folder_in_use, folder_lock
from washout_gym.train.scenarios.scenario_files import import_recording

HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s"


def _recording(folder: Path, name: str) -> Path:
    p = folder / f"{name}.csv"
    rows = "".join(f"{i * 0.05:.2f},0.1,0,-9.81,0,0,0\n" for i in range(601))
    p.write_text(f"# name: {name}\n{HEADER}\n{rows}", encoding="utf-8")
    return p


def _entries(config: Path) -> list[str]:
    data = yaml.safe_load(config.read_text(encoding="utf-8"))
    return [e["name"] for e in data["recordings"]["files"]]


def test_import_into_pkg_name_is_refused(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    rec = _recording(tmp_path, "mine")
    with pytest.raises(ScenarioError, match="a shipped config .pkg:NAME. is never written"):
        import_recording(rec, "pkg:scenarios.yaml")
    assert not list(tmp_path.glob("pkg:*"))  # no local file literally named pkg:...


def test_import_into_the_installed_package_is_refused(tmp_path: Path) -> None:
    shipped = config_root() / "scenarios.yaml"
    before = shipped.read_bytes()
    rec = _recording(tmp_path, "mine")
    with pytest.raises(ScenarioError, match="inside the installed washout-gym package"):
        import_recording(rec, shipped)
    with pytest.raises(ScenarioError, match="inside the installed washout-gym package"):
        import_recording(rec, config_root() / "new_library.yaml")  # nor a new file there
    assert shipped.read_bytes() == before
    assert not (config_root() / "new_library.yaml").exists()


def test_import_into_a_link_into_the_package_is_refused(tmp_path: Path) -> None:
    link = tmp_path / "lib.yaml"
    link.symlink_to(config_root() / "scenarios.yaml")
    with pytest.raises(ScenarioError, match="symbolic link"):
        import_recording(_recording(tmp_path, "mine"), link)
    assert link.is_symlink()


def test_import_into_a_symlink_is_refused_and_the_link_kept(tmp_path: Path) -> None:
    real = tmp_path / "real.yaml"
    import_recording(_recording(tmp_path, "first"), real)
    link = tmp_path / "link.yaml"
    link.symlink_to(real)
    before = real.read_bytes()
    with pytest.raises(ScenarioError, match="symbolic link.*give the file it points to"):
        import_recording(_recording(tmp_path, "second"), link)
    assert link.is_symlink() and real.read_bytes() == before


def test_import_into_a_read_only_file_is_refused(tmp_path: Path) -> None:
    # also as root, who may write anything: the file's mode says what its owner meant
    target = tmp_path / "lib.yaml"
    import_recording(_recording(tmp_path, "first"), target)
    target.chmod(0o444)
    before = target.read_bytes()
    with pytest.raises(ScenarioError, match="read-only"):
        import_recording(_recording(tmp_path, "second"), target)
    assert target.read_bytes() == before
    assert not target.stat().st_mode & stat.S_IWUSR


def test_import_into_a_read_only_file_is_refused_by_its_mode(tmp_path: Path,
                                                             monkeypatch) -> None:
    # as root os.access says "writable" for any file: check the refusal through os.access
    target = tmp_path / "lib.yaml"
    import_recording(_recording(tmp_path, "first"), target)
    before = target.read_bytes()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == target
                        else real_access(p, mode))
    with pytest.raises(ScenarioError, match="read-only"):
        import_recording(_recording(tmp_path, "second"), target)
    assert target.read_bytes() == before


def test_import_keeps_the_file_mode(tmp_path: Path) -> None:
    target = tmp_path / "lib.yaml"
    import_recording(_recording(tmp_path, "first"), target)
    target.chmod(0o600)
    import_recording(_recording(tmp_path, "second"), target)
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    assert _entries(target) == ["first", "second"]


def _import_one(args: tuple[str, str, multiprocessing.synchronize.Barrier]) -> str:
    rec, target, barrier = args
    barrier.wait(timeout=60)
    try:
        import_recording(rec, target)
        return "ok"
    except ScenarioError as exc:  # pragma: no cover - reported by the assertion
        return str(exc)


def _run_import(rec: str, target: str, barrier) -> None:  # noqa: ANN001
    result = _import_one((rec, target, barrier))
    if result != "ok":  # pragma: no cover
        raise SystemExit(result)


def test_concurrent_imports_lose_no_entry(tmp_path: Path) -> None:
    target = tmp_path / "lib.yaml"
    import_recording(_recording(tmp_path, "seed"), target)
    recs = [_recording(tmp_path, f"flight{i}") for i in range(8)]
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(len(recs))
    procs = [ctx.Process(target=_run_import, args=(str(r), str(target), barrier))
             for r in recs]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
    assert [p.exitcode for p in procs] == [0] * len(recs)
    assert sorted(_entries(target)) == sorted(["seed"] + [f"flight{i}" for i in range(8)])
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


def _hold_lock(path: str, ready, done) -> None:  # noqa: ANN001
    with folder_lock(path):
        ready.set()
        done.wait(timeout=60)


def test_import_waits_for_a_held_lock(tmp_path: Path) -> None:
    target = tmp_path / "lib.yaml"
    import_recording(_recording(tmp_path, "seed"), target)
    late = _recording(tmp_path, "late")
    ctx = multiprocessing.get_context("fork")
    ready, done = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold_lock, args=(str(tmp_path), ready, done))
    holder.start()
    try:
        assert ready.wait(timeout=30)
        p = ctx.Process(target=import_recording, args=(str(late), str(target)))
        p.start()
        p.join(timeout=1.0)
        assert p.is_alive()  # waits for the other importer instead of racing it
        assert _entries(target) == ["seed"]
    finally:
        done.set()
        holder.join(timeout=30)
    p.join(timeout=60)
    assert p.exitcode == 0 and _entries(target) == ["seed", "late"]


def test_concurrent_evaluations_into_one_output_are_refused(tmp_path: Path) -> None:
    from washout_gym.train.commands.cli import main

    out = tmp_path / "results"
    with folder_held(out):
        status = main(["evaluate", "--agents", "reference", "--scenarios", "steps-surge-s0",
                       "--output", str(out), "--no-plots", "--no-progress"])
        assert status == 2
        assert not (out / "results.csv").exists()


def test_folder_in_use_is_reentrant_in_one_process(tmp_path: Path) -> None:
    with folder_in_use(tmp_path / "r", "results folder", InputError):
        with folder_in_use(tmp_path / "r", "results folder", InputError):
            pass
    with folder_held(tmp_path / "r"):
        with pytest.raises(InputError, match="in use by another washout-gym process"):
            with folder_in_use(tmp_path / "r", "results folder", InputError):
                pass


def test_export_into_the_installed_package_or_a_link_is_refused(tmp_path: Path) -> None:
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.scenarios.scenario_files import export_scenario

    sc = ScenarioLibrary.from_config("pkg:scenarios.yaml").get("steps-surge-s0")
    with pytest.raises(ScenarioError, match="inside the installed washout-gym package"):
        export_scenario(sc, config_root() / "recordings" / "x.csv")
    assert not (config_root() / "recordings" / "x.csv").exists()
    link = tmp_path / "link.csv"
    link.symlink_to(tmp_path / "elsewhere.csv")
    with pytest.raises(ScenarioError, match="symbolic link"):
        export_scenario(sc, link)
    assert export_scenario(sc, tmp_path / "ok.csv")[1].is_file()


def test_a_failed_block_leaves_nothing_its_folder_lock_created(tmp_path: Path) -> None:
    """A block that fails inside ``folder_in_use`` removes the lock file and the folders that
    call created (the empty ones); what was there before, and what the block wrote, stay."""
    new = tmp_path / "a" / "b" / "results"
    with pytest.raises(InputError, match="bad agent"):
        with folder_in_use(new, "results folder", InputError):
            assert (new / ".lock").is_file()
            raise InputError("bad agent")
    assert not (tmp_path / "a").exists()
    # a folder of the user's: its files and its own lock file are kept, a new lock removed
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    with pytest.raises(KeyboardInterrupt):
        with folder_in_use(mine, "results folder", InputError):
            raise KeyboardInterrupt
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    (mine / ".lock").write_text("")
    with pytest.raises(InputError):
        with folder_in_use(mine, "results folder", InputError):
            raise InputError("bad config")
    assert sorted(p.name for p in mine.iterdir()) == [".lock", "notes.txt"]
    # an empty folder that was there before stays; a folder the block wrote into stays with
    # what it wrote (only the lock goes)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError):
        with folder_in_use(empty, "results folder", InputError):
            raise InputError("bad config")
    assert empty.is_dir() and not list(empty.iterdir())
    with pytest.raises(InputError):
        with folder_in_use(tmp_path / "partial", "results folder", InputError):
            (tmp_path / "partial" / "results.csv").write_text("a\n")
            raise InputError("late failure")
    assert [p.name for p in (tmp_path / "partial").iterdir()] == ["results.csv"]
    # a run that succeeds keeps its lock file; a nested (re-entrant) failure leaves the
    # outer holder's folder alone
    with folder_in_use(tmp_path / "ok", "results folder", InputError):
        with pytest.raises(InputError):
            with folder_in_use(tmp_path / "ok", "results folder", InputError):
                raise InputError("inner")
        assert (tmp_path / "ok" / ".lock").is_file()
    assert (tmp_path / "ok" / ".lock").is_file()


def test_a_lock_file_removed_under_a_waiting_locker_is_not_held(tmp_path: Path,
                                                                monkeypatch) -> None:
    """A process that opened ``.lock`` just before its holder removed it (a failed run's own)
    locks the file that is at the path, not the removed one nobody else can see."""
    import builtins

    import washout_gym.envs.util.io as wio

    lock = tmp_path / "f" / ".lock"
    lock.parent.mkdir()
    lock.write_text("")
    real_open = builtins.open
    opened: list[int] = []

    def open_then_removed(file: Any, *args: Any, **kwargs: Any) -> Any:
        fh = real_open(file, *args, **kwargs)
        opened.append(os.fstat(fh.fileno()).st_ino)
        if len(opened) == 1:
            Path(file).unlink()  # its holder's clean-up, between our open and our flock
        return fh

    monkeypatch.setattr(wio, "open", open_then_removed, raising=False)
    with wio.exclusive_lock(lock) as held:
        assert held is not None and len(opened) == 2
        assert os.fstat(held.fileno()).st_ino == os.stat(lock).st_ino == opened[1]


def _bad_train_config(folder: Path) -> str:
    (folder / "train.yaml").write_text(yaml.safe_dump({
        "algo": "ppo", "total_timesteps": 32, "n_envs": 2, "output": "unused",
        "env": {"config": "env/spms.yaml",
                "overrides": {"scenarios": {"names": ["no-such-scenario"]},
                              "max_episode_steps": 4}},
        "hyperparameters": {"n_steps": 16, "batch_size": 32}}))
    return str(folder / "train.yaml")


@pytest.mark.parametrize("command", [
    ["evaluate", "--agents", "reference", "--config", "no-such-env.yaml", "--no-plots"],
    ["tune", "--config", "tune/demo.yaml", "--front-budget", "1"],
    ["tune", "--policy", "tune/policy_demo.yaml", "--resume"],
    ["fit-forecast", "--seed", "-1"],
    ["train", "--config", "TRAIN_YAML"],
])
def test_a_command_that_fails_after_taking_its_folder_leaves_nothing(
        tmp_path: Path, command: list[str], capsys) -> None:
    """Before: each of these failed after taking the folder lock and left OUT holding only
    its ``.lock`` (or, for train, RUN/.lock). A folder of the user's keeps what it had."""
    from washout_gym.train.commands.cli import main

    argv = [_bad_train_config(tmp_path) if a == "TRAIN_YAML" else a for a in command]
    out = tmp_path / "new" / "out"
    assert main([*argv, "--output", str(out), "--no-progress"]) == 2
    assert "error:" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert main([*argv, "--output", str(mine), "--no-progress"]) == 2
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_a_failed_experiment_leaves_no_empty_output_folder(tmp_path: Path, capsys) -> None:
    """Before: the experiment made OUTPUT/agents/ when it started, so one failing at once (a
    missing tune config) left an empty OUTPUT/agents/ behind."""
    from washout_gym.train.commands.cli import main

    out = tmp_path / "res"
    assert main(["experiment", "--tune-config", str(tmp_path / "missing.yaml"), "--runs",
                 str(tmp_path / "runs"), "--output", str(out), "--no-oracle", "--no-progress",
                 "--no-plots"]) == 2
    assert "missing.yaml" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_export_never_replaces_a_file_that_appeared_after_the_check(
        tmp_path: Path, monkeypatch, capsys, suffix: str) -> None:
    """``scenarios export NAME FILE`` without --overwrite: a FILE created by another process
    between the check and the write is an error naming it and is left as it is (before: the
    atomic replace silently wrote over it)."""
    from washout_gym.train.commands.cli import main
    from washout_gym.train.scenarios import scenario_files

    target = tmp_path / f"flight{suffix}"
    real_check = scenario_files.export_target
    checks: list[Path] = []

    def check_then_appears(path: str | Path, overwrite: bool = False) -> Path:
        out = real_check(path, overwrite)
        checks.append(out)
        if len(checks) == 2:  # the check export_scenario makes just before it writes
            out.write_text("another process's file\n")
        return out

    monkeypatch.setattr(scenario_files, "export_target", check_then_appears)
    assert main(["scenarios", "export", "steps-surge-s0", str(target)]) == 2
    err = capsys.readouterr().err
    assert len(checks) == 2
    assert "appeared while the scenario was being written" in err and target.name in err
    assert "--overwrite" in err
    assert target.read_text() == "another process's file\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no temporary file
    # with --overwrite the same race replaces it, as asked
    checks.clear()
    assert main(["scenarios", "export", "steps-surge-s0", str(target), "--overwrite"]) == 0
    assert target.read_bytes() != b"another process's file\n"
