"""envs/util/progress.py: a bar on a terminal, whole plain lines (never a carriage return) in a
log."""

from __future__ import annotations

import io

import pytest

from washout_gym.envs.util import progress as P
from washout_gym.envs.util.errors import ConfigError


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


class TTY(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeClock:
    c = FakeClock()
    monkeypatch.setattr(P.time, "monotonic", c)
    monkeypatch.delenv(P.ENV_VAR, raising=False)
    return c


def test_mode_follows_the_stream_and_the_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(P.ENV_VAR, raising=False)
    monkeypatch.setenv("TERM", "xterm")
    assert P.progress_mode(io.StringIO()) == "lines"
    assert P.progress_mode(TTY()) == "bar"
    monkeypatch.setenv("TERM", "dumb")
    assert P.progress_mode(TTY()) == "lines"
    for mode in ("bar", "lines", "off"):
        monkeypatch.setenv(P.ENV_VAR, mode)
        assert P.progress_mode(io.StringIO()) == mode
    monkeypatch.setenv(P.ENV_VAR, "fancy")
    with pytest.raises(ConfigError, match="WASHOUT_GYM_PROGRESS.*'fancy'.*bar"):
        P.progress_mode(io.StringIO())


def test_lines_at_each_ten_percent_and_a_last_line(clock: FakeClock) -> None:
    out = io.StringIO()
    with P.progress(1000, "train ppo", "steps", stream=out) as bar:
        for _ in range(100):
            clock.t += 0.5          # 10 steps every 0.5 s: 10 % every 5 s
            bar.update(10)
            bar.set_postfix(best="-0.66")
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 10                  # 10 %, ..., 90 %, then the last line
    assert lines[0] == ("train ppo: 100/1,000 steps (10 %), 5.0 s, 20 steps/s, "
                        "~45 s left; best=-0.66")
    assert lines[4].startswith("train ppo: 500/1,000 steps (50 %), 25 s,")
    assert lines[-1] == "train ppo: done, 1,000/1,000 steps (100 %), 50 s, 20 steps/s; best=-0.66"


def test_heartbeat_when_ten_percent_takes_long_and_fast_loops_stay_short(
        clock: FakeClock) -> None:
    out = io.StringIO()
    bar = P.progress(100, "tune", "evals", stream=out)
    for _ in range(5):
        clock.t += 4.0             # 1 % every 4 s: a line every 10 s, not every 10 %
        bar.update(1)
    assert len(out.getvalue().splitlines()) == 1   # at 12 s
    clock.t += 30.0
    bar.update(1)
    assert len(out.getvalue().splitlines()) == 2
    bar.close()
    bar.close()                                     # closing twice writes one last line
    assert len(out.getvalue().splitlines()) == 3
    fast = io.StringIO()
    with P.progress(10_000, "scenarios", stream=fast) as b:
        for _ in range(10_000):
            clock.t += 1e-5
            b.update()
    assert fast.getvalue().splitlines() == [fast.getvalue().splitlines()[-1]]
    assert "done, 10,000/10,000" in fast.getvalue()


def test_transient_bars_write_only_heartbeats(clock: FakeClock) -> None:
    out = io.StringIO()
    with P.progress(100, "eval reference", leave=False, stream=out) as bar:
        for _ in range(100):
            clock.t += 0.05
            bar.update()
    assert out.getvalue() == ""          # 5 s of work: silent in a log
    with P.progress(100, "eval ppo", leave=False, stream=out) as bar:
        for _ in range(100):
            clock.t += 0.5
            bar.update()
    lines = out.getvalue().splitlines()
    assert len(lines) == 5                     # every 10 s, no "done" line
    assert lines[0].startswith("eval ppo: 20/100 it (20 %), 10 s")
    assert not any("done" in line for line in lines)


def test_unknown_total_and_resumed_count(clock: FakeClock) -> None:
    out = io.StringIO()
    bar = P.progress(None, "fly", "scenarios", stream=out)
    clock.t += 12.0
    bar.update(3)
    assert out.getvalue().splitlines() == ["fly: 3 scenarios, 12 s, 0.25 scenarios/s"]
    resumed = P.progress(100, "train", "steps", initial=50, stream=out)
    clock.t += 1.0
    resumed.update(10)
    assert "train: 60/100 steps (60 %), 1.0 s, 10 steps/s, ~4.0 s left" in out.getvalue()


def test_off_and_track(clock: FakeClock, monkeypatch: pytest.MonkeyPatch) -> None:
    out = io.StringIO()
    assert list(P.track(range(5), "x", enabled=False, stream=out)) == [0, 1, 2, 3, 4]
    assert out.getvalue() == ""
    assert list(P.track(iter([1, 2]), "y", stream=out)) == [1, 2]
    assert out.getvalue().startswith("y: done, 2 it,")
    monkeypatch.setenv(P.ENV_VAR, "off")
    quiet = io.StringIO()
    assert list(P.track([1, 2, 3], "z", stream=quiet)) == [1, 2, 3]
    assert quiet.getvalue() == ""


def test_bar_on_a_terminal(clock: FakeClock) -> None:
    tty = TTY()
    with P.progress(10, "bar", stream=tty) as bar:
        assert bar.mode == "bar"
        bar.update(10)
    assert "\r" in tty.getvalue()       # tqdm's frames, only on a terminal


@pytest.mark.parametrize(("seconds", "text"), [(4.25, "4.2 s"), (42.0, "42 s"),
                                               (75.2, "1 min 15 s"), (3700.0, "1 h 1 min")])
def test_format_duration(seconds: float, text: str) -> None:
    assert P.format_duration(seconds) == text


def test_a_silent_stage_still_reports_every_heartbeat(monkeypatch) -> None:
    """A long stage that calls no update (a fit, a cost table) still prints a line at least
    every HEARTBEAT_S in a log, from the heartbeat thread; none after close."""
    import io
    import time

    import washout_gym.envs.util.progress as P

    monkeypatch.setenv(P.ENV_VAR, "lines")
    monkeypatch.setattr(P, "HEARTBEAT_S", 0.2)
    out = io.StringIO()
    bar = P.Progress(4, "fit-context", "stages", stream=out)
    time.sleep(2.0)                   # ten heartbeat periods; one line is all that is required
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) >= 2 and lines[-1].startswith("fit-context: done")
    assert all(line.startswith("fit-context: 0/4 stages") for line in lines[:-1])
    time.sleep(0.5)
    assert out.getvalue().splitlines() == lines
