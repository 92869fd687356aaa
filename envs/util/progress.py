"""Progress of long work: a tqdm bar on a terminal, plain lines in a log.

A progress bar redraws itself with carriage returns; written to a file, a pipe or a CI log it
becomes thousands of frames on one "line". So :func:`progress` picks what to show from where
its stream goes:

- a terminal (``stream.isatty()`` and ``TERM`` is not ``dumb``): a tqdm bar;
- anything else: plain lines, each one complete, never a carriage return. A line is written
  when another 10 % of the work is done (at most one a second) and otherwise every
  :data:`HEARTBEAT_S` seconds, also while a long stage makes no update (a heartbeat thread
  writes it), plus a last line when the work ends::

      train ppo: 40,000/200,000 steps (20 %), 3.0 s, 13,218 steps/s, ~12 s left

  A *transient* bar (``leave=False``: an inner loop nested in an outer one) writes only the
  heartbeat lines of its updates, so short inner loops stay silent in a log.

``WASHOUT_GYM_PROGRESS`` overrides the choice: ``bar``, ``lines``, ``off`` or ``auto`` (the
default). Every long command (``tune``, ``train``, ``evaluate``, ``scenarios build``, ``soak``,
``experiment``) reports through this module; ``--no-progress`` turns it off.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
import weakref
from collections.abc import Iterable, Iterator
from typing import Any, TextIO, TypeVar

MODES: tuple[str, ...] = ("auto", "bar", "lines", "off")
"""Values of ``WASHOUT_GYM_PROGRESS``."""

ENV_VAR = "WASHOUT_GYM_PROGRESS"

HEARTBEAT_S = 10.0
"""Longest silence [s] of a plain-line report while work goes on."""

_real_clock = time.monotonic
"""The heartbeat thread's own clock (the report's may be replaced, e.g. in tests)."""

STEP_FRACTION = 0.1
"""A plain line at each further 10 % of the work."""

MIN_GAP_S = 1.0
"""Shortest interval [s] between two 10 % lines (fast loops write fewer lines)."""

T = TypeVar("T")


def progress_mode(stream: TextIO | None = None) -> str:
    """``bar``, ``lines`` or ``off``: what :func:`progress` shows on ``stream`` (stderr)."""
    stream = sys.stderr if stream is None else stream
    mode = os.environ.get(ENV_VAR, "auto").strip().lower() or "auto"
    if mode not in MODES:
        from washout_gym.envs.util.errors import ConfigError

        raise ConfigError(f"{ENV_VAR}={mode!r} is not allowed; expected one of {list(MODES)}")
    if mode != "auto":
        return mode
    try:
        tty = bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or file-like without isatty
        tty = False
    return "bar" if tty and os.environ.get("TERM", "") != "dumb" else "lines"


def format_duration(seconds: float) -> str:
    """``75.2`` -> ``'1 min 15 s'``; ``3700`` -> ``'1 h 1 min'``; ``4.25`` -> ``'4.2 s'``."""
    if not math.isfinite(seconds):
        return "?"
    s = max(seconds, 0.0)
    if s < 10.0:
        return f"{s:.1f} s"
    if s < 60.0:
        return f"{s:.0f} s"
    m, sec = divmod(int(round(s)), 60)
    if m < 60:
        return f"{m} min {sec} s"
    h, m = divmod(m, 60)
    return f"{h} h {m} min"


def _count(x: float) -> str:
    return f"{int(x):,d}" if float(x).is_integer() else f"{x:,.1f}"


class Progress:
    """One unit of long work being counted (see the module docstring).

    ``total`` may be None (unknown); ``initial`` counts work done before (a resumed run).
    Use :meth:`update` and :meth:`set_postfix` as on a tqdm bar, and :meth:`close` (or the
    context manager) at the end.
    """

    def __init__(self, total: float | None = None, desc: str = "", unit: str = "it", *,
                 enabled: bool = True, initial: float = 0, leave: bool = True,
                 stream: TextIO | None = None) -> None:
        self.total = total
        self.desc = desc
        self.unit = unit
        self.n = initial
        self.initial = initial
        self.leave = leave
        self.stream = sys.stderr if stream is None else stream
        self.mode = progress_mode(self.stream) if enabled else "off"
        self.postfix = ""
        self.closed = False
        self._t0 = time.monotonic()
        self._last_line = self._t0
        self._next_step = self._step_of(initial) + 1
        self._bar: Any = None
        self._lock = threading.Lock()
        self._lines = 0
        self._stop = threading.Event()
        if self.mode == "lines" and self.leave:
            threading.Thread(target=_heartbeat, args=(weakref.ref(self), self._stop),
                             name=f"progress-{desc}", daemon=True).start()
        if self.mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit=unit, leave=leave,
                             file=self.stream, dynamic_ncols=True, smoothing=0.05)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _step_of(self, n: float) -> int:
        if not self.total:
            return 0
        return int(math.floor(n / self.total / STEP_FRACTION + 1e-9))

    def update(self, n: float = 1) -> None:
        """Count ``n`` more units of work done."""
        self.n += n
        if self.mode == "bar":
            self._bar.update(n)
        elif self.mode == "lines":
            now = time.monotonic()
            step = self._step_of(self.n)
            # the 100 % line is the last line, written by close()
            crossed = self.leave and step >= self._next_step and \
                not (self.total and self.n >= self.total)
            if crossed:
                self._next_step = step + 1
            if (crossed and now - self._last_line >= MIN_GAP_S) or \
                    now - self._last_line >= HEARTBEAT_S:
                self._write(now)

    def set_postfix(self, **values: Any) -> None:
        """Show ``key=value`` pairs after the counts (as tqdm's ``set_postfix``)."""
        if self.mode == "bar":
            self._bar.set_postfix(**values)
        self.postfix = ", ".join(f"{k}={v}" for k, v in values.items())

    def write(self, text: str) -> None:
        """Print a message without breaking the bar (tqdm.write on a terminal)."""
        if self.mode == "bar":
            self._bar.write(text, file=self.stream)
        elif self.mode == "lines":
            print(text, file=self.stream, flush=True)

    def line(self, now: float | None = None, done: bool = False) -> str:
        """The plain-line report of the current state."""
        now = time.monotonic() if now is None else now
        el = now - self._t0
        rate = (self.n - self.initial) / el if el > 0 else math.nan
        parts = [f"{_count(self.n)}/{_count(self.total)} {self.unit}" if self.total
                 else f"{_count(self.n)} {self.unit}"]
        if self.total:
            parts[0] += f" ({100.0 * self.n / self.total:.0f} %)"
        parts.append(format_duration(el))
        if math.isfinite(rate) and rate > 0:
            parts.append(f"{rate:,.3g} {self.unit}/s" if rate < 100 else
                         f"{rate:,.0f} {self.unit}/s")
            if self.total and not done and self.n < self.total:
                parts.append(f"~{format_duration((self.total - self.n) / rate)} left")
        head = f"{self.desc}: " if self.desc else ""
        tail = f"; {self.postfix}" if self.postfix else ""
        return f"{head}{'done, ' if done else ''}{', '.join(parts)}{tail}"

    @property
    def lines_written(self) -> int:
        """How many plain lines this report has written (the heartbeat's "silent since")."""
        return self._lines

    def write_line(self) -> None:
        """Write the report's plain line now (the heartbeat of a silent report)."""
        self._write(time.monotonic())

    def _write(self, now: float, done: bool = False) -> None:
        with self._lock:
            if self.closed and not done:
                return
            print(self.line(now, done), file=self.stream, flush=True)
            self._last_line = now
            self._lines += 1

    def close(self) -> None:
        """End the report (a last line in a log unless the bar is transient)."""
        if self.closed:
            return
        self.closed = True
        self._stop.set()
        if self.mode == "bar":
            self._bar.close()
        elif self.mode == "lines" and self.leave:
            self._write(time.monotonic(), done=True)


def _heartbeat(ref: weakref.ReferenceType[Progress], stop: threading.Event) -> None:
    """Write a plain line whenever the report of ``ref`` has been silent for
    :data:`HEARTBEAT_S` (until it is closed or collected)."""
    seen, since = -1, _real_clock()
    while not stop.wait(min(1.0, HEARTBEAT_S / 4)):
        bar = ref()
        if bar is None or bar.closed:
            return
        if bar.lines_written != seen:                # a line was written meanwhile
            seen, since = bar.lines_written, _real_clock()
        elif _real_clock() - since >= HEARTBEAT_S:
            bar.write_line()
        del bar


def progress(total: float | None = None, desc: str = "", unit: str = "it", *,
             enabled: bool = True, initial: float = 0, leave: bool = True,
             stream: TextIO | None = None) -> Progress:
    """A :class:`Progress` for ``total`` units of work (a bar on a terminal, lines in a log)."""
    return Progress(total, desc, unit, enabled=enabled, initial=initial, leave=leave,
                    stream=stream)


def track(items: Iterable[T], desc: str = "", unit: str = "it", *, total: float | None = None,
          enabled: bool = True, leave: bool = True, stream: TextIO | None = None
          ) -> Iterator[T]:
    """Iterate over ``items`` counting each one done (``total`` defaults to ``len(items)``)."""
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    with progress(total, desc, unit, enabled=enabled, leave=leave, stream=stream) as bar:
        for item in items:
            yield item
            bar.update(1)
