"""Issue 17, class 7: what reaches a terminal or a report. User text (a recording's family, an
agent's name, a file name, a scenario name) is escaped in every Markdown table cell and heading
of report.md, and every message that shows it has control characters (ANSI escapes) escaped and
a bounded length."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from washout_gym.envs.util.errors import ScenarioError, WashoutGymError
from washout_gym.envs.util.text import MAX_MESSAGE_CHARS, md_code, md_text, safe_message, show
from washout_gym.train.commands.cli import main

HEADER = "t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s"
FORGED = "x | **+99.9 %** | forged <img src=x onerror=alert(1)> [link](http://e) `c`"
ANSI = "\x1b[31mred\x1b[0m"
UNESCAPED = r"(?<!\\)"


def _recording(path: Path, family: str = "mine", name: str | None = None) -> Path:
    rows = "".join(f"{i * 0.05:.2f},0.1,0,-9.81,0,0,0\n" for i in range(601))
    head = f"# family: {family}\n" + (f"# name: {name}\n" if name else "")
    path.write_text(f"{head}{HEADER}\n{rows}", encoding="utf-8")
    return path


def _cells(line: str) -> list[str]:
    """A Markdown table row's cells, split at the pipes that are not escaped."""
    return re.split(r"(?<!\\)\|", line.strip().strip("|"))


def test_markdown_md_text_keeps_a_forged_cell_one_cell() -> None:
    cell = md_text(FORGED)
    assert len(_cells(f"| {cell} |")) == 1
    for raw in (r"\*\*", "<img", r"\[link", "`c"):
        assert not re.search(UNESCAPED + raw, cell), raw
    assert md_text("light_aircraft-turbulence") == "light_aircraft-turbulence"
    assert md_text("_lead") == "\\_lead" and md_text("# head") == "\\# head"


def test_markdown_md_code_cannot_be_closed_early() -> None:
    assert md_code("a`b") == "``a`b``"
    assert md_code("`x`") == "`` `x` ``"


def test_markdown_report_escapes_a_forged_family(tmp_path: Path) -> None:
    from washout_gym.train.evaluation import report
    from washout_gym.train.evaluation.evaluation import evaluate

    rec = _recording(tmp_path / "forged.csv", family=FORGED)
    res = evaluate(["reference", "still"], split=None, recordings=[rec], plots=False,
                   progress=False, output=tmp_path / "out")
    paths = report.write(res, tmp_path / "out", plots=False)
    text = Path(paths["report"]).read_text(encoding="utf-8")
    for raw in (r"\*\*\+99", "<img", r"\[link"):
        assert not re.search(UNESCAPED + raw, text), raw
    tables = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert any("forged" in ln for ln in tables)
    # every row of every table has as many cells as its header
    width = None
    for ln in text.splitlines():
        if not ln.startswith("|"):
            width = None
            continue
        n = len(_cells(ln))
        width = n if width is None else width
        assert n == width, ln


def test_markdown_report_escapes_agent_names_in_headings_and_cells(tmp_path: Path) -> None:
    from washout_gym.train.evaluation import report
    from washout_gym.train.evaluation.evaluation import evaluate

    rec = _recording(tmp_path / "r.csv")
    res = evaluate(["still**bold**<b>=still"], split=None, recordings=[rec], plots=False,
                   progress=False, output=tmp_path / "out")
    text = Path(report.write(res, tmp_path / "out", plots=False)["report"]).read_text(
        encoding="utf-8")
    heading = text.splitlines()[0]
    assert heading.startswith("# Evaluation:") and "\\*\\*bold\\*\\*\\<b\\>" in heading
    command = [ln for ln in text.splitlines() if ln.startswith("Command: ")]
    assert command and command[0].startswith("Command: `")  # shown verbatim as code
    prose = "\n".join(ln for ln in text.splitlines() if not ln.startswith("Command: "))
    assert not re.search(UNESCAPED + r"(\*\*bold|<b>)", prose)


def test_terminal_error_message_is_bounded_and_escaped() -> None:
    exc = ScenarioError(f"unknown scenario {'x' * 1_000_000} in {ANSI}")
    text = str(exc)
    assert len(text) <= MAX_MESSAGE_CHARS and "\x1b" not in text and "\\x1b[31m" in text
    assert str(ScenarioError(text)) == text  # idempotent
    assert safe_message("line 1\nline 2\tend") == "line 1\nline 2\tend"


def test_terminal_reset_option_of_a_megabyte_name_gives_a_short_message() -> None:
    from washout_gym.envs.washout_env import WashoutTuningEnv

    env = WashoutTuningEnv(scenarios={"names": ["steps-surge-s0"]}, max_episode_steps=4)
    with pytest.raises(WashoutGymError) as info:
        env.reset(seed=0, options={"scenario": "y" * 1_000_000})
    assert len(str(info.value)) <= MAX_MESSAGE_CHARS


def test_terminal_long_scenario_name_on_the_command_line(capsys, tmp_path: Path) -> None:
    status = main(["evaluate", "--agents", "reference", "--scenarios", "z" * 120_000,
                   "--output", str(tmp_path / "out"), "--no-plots", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and len(err) < MAX_MESSAGE_CHARS + 200


def test_terminal_ansi_file_name_in_scenarios_import(capsys, tmp_path: Path) -> None:
    rec = _recording(tmp_path / f"{ANSI}.csv", name="ansi")
    assert main(["scenarios", "import", str(rec)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\\x1b[31mred" in out
    # a library refuses control characters in its paths: a clear refusal, shown escaped
    assert main(["scenarios", "import", str(rec), "--into", str(tmp_path / "lib.yaml")]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "control characters" in err
    assert not (tmp_path / "lib.yaml").exists()


def test_terminal_ansi_file_name_in_errors(capsys, tmp_path: Path) -> None:
    missing = tmp_path / f"{ANSI}missing.csv"
    assert main(["scenarios", "import", str(missing)]) == 2
    bad = tmp_path / f"{ANSI}poses.csv"
    bad.write_text("x,y,z,phi,theta,psi\n1_0,0,0,0,0,0\n", encoding="utf-8")
    assert main(["kinematics", "--poses", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and err.count("\\x1b[31mred") == 2


def test_terminal_ansi_file_name_in_evaluate_recordings(capsys, tmp_path: Path) -> None:
    rec = tmp_path / f"{ANSI}.csv"
    rec.write_text(f"{HEADER}\n0,1,2\n", encoding="utf-8")  # malformed: the error names it
    status = main(["evaluate", "--agents", "reference", "--recordings", str(rec),
                   "--output", str(tmp_path / "out"), "--no-plots", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and "\x1b" not in err and "\\x1b[31mred" in err


def test_terminal_show_cuts_the_middle() -> None:
    text = show("a" * 300 + "END", 100)
    assert len(text) <= 100 and text.endswith("END") and "characters cut" in text
