"""Leg lengths, margins and predicted limits of SPMS poses (``washout-gym kinematics``).

Poses are (x, y, z [m, simulator frame S: x fwd, y right, z UP], phi, theta, psi [rad]), from
the command line (:func:`parse_pose_args`) or a CSV file (:func:`read_poses_csv`, header exactly
``x,y,z,phi,theta,psi``). For each pose :func:`kinematics_report` gives the six leg lengths [m]
(seed eq. 9), their margins to the stroke [m], and the translational position limits predicted
by the exact and the seed method (seed Appendix A; Table 2 included) [m, S frame], one
JSON-ready object per pose (what ``--json`` prints)::

    {"legs_m": [6], "margins_m": [6],
     "limits": {"exact": {"x": [neg, pos], "y": [...], "z": [...]}, "seed": {...}}}

A pose outside the stroke, a malformed CSV row or a non-finite number is an :class:`InputError`.
A pose file is read one line at a time and reported in chunks of :data:`CHUNK_POSES` poses
(:func:`iter_pose_chunks`), so memory stays flat whatever the file's size.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.physics.hexapod import METHODS, Hexapod
from washout_gym.envs.util.errors import InputError
from washout_gym.envs.util.reading import iter_lines, parse_float
from washout_gym.envs.util.text import quote, show

HEADER = ("x", "y", "z", "phi", "theta", "psi")
"""The CSV header, exactly (units: m, m, m, rad, rad, rad; frame S)."""


def _number(text: str, where: str, name: str) -> float:
    try:
        v = parse_float(text)
    except ValueError:
        raise InputError(f"{where}: {name} = {quote(text)} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: {name} = {quote(text)} is not a finite number")
    return v


def parse_pose_args(values: list[str]) -> tuple[np.ndarray, list[str]]:
    """``--pose`` values -> ``((1, 6) pose, [label])``."""
    pose = [_number(v, "--pose", n) for v, n in zip(values, HEADER)]
    return np.array([pose]), ["--pose"]


CHUNK_POSES = 4096
"""Poses read, checked and reported at a time: what ``--poses`` holds in memory does not grow
with the file (about 5 MB for a chunk, whatever the file's size)."""


def iter_pose_chunks(path: str | Path, chunk: int = CHUNK_POSES
                     ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Read a pose CSV one line at a time, yielding ``((n, 6) poses [m, rad; frame S],
    (n,) line numbers)`` of at most ``chunk`` poses.

    The header must be exactly ``x,y,z,phi,theta,psi`` (whitespace around names ignored);
    blank lines are skipped; every other row must hold six finite numbers (the strict number
    grammar of :func:`~washout_gym.envs.util.reading.parse_float`). Errors name the file and the
    line.
    """
    p = Path(path)
    shown = show(p)
    header_seen = False
    rows: list[list[float]] = []
    lines: list[int] = []
    total = 0
    for line, text in iter_lines(p, "pose file", InputError):  # bounded size and lines
        row = next(csv.reader([text]), [])
        if not any(c.strip() for c in row):
            continue
        if not header_seen:
            if tuple(c.strip() for c in row) != HEADER:
                raise InputError(f"{shown}: line {line}: header {quote(','.join(row))} is not "
                                 f"allowed; expected exactly {','.join(HEADER)!r}")
            header_seen = True
            continue
        where = f"{shown}: line {line}"
        if len(row) != 6:
            raise InputError(f"{where}: {len(row)} columns ({quote(','.join(row))}); expected 6 "
                             f"({','.join(HEADER)})")
        rows.append([_number(c.strip(), where, n) for c, n in zip(row, HEADER)])
        lines.append(line)
        if len(rows) >= chunk:
            total += len(rows)
            yield np.array(rows), np.array(lines, dtype=np.int64)
            rows, lines = [], []
    if not header_seen:
        raise InputError(f"{shown}: empty file; expected the header {','.join(HEADER)!r} "
                         f"and one pose per row")
    if rows:
        total += len(rows)
        yield np.array(rows), np.array(lines, dtype=np.int64)
    if not total:
        raise InputError(f"{shown}: no poses after the header")


def read_poses_csv(path: str | Path) -> tuple[np.ndarray, list[str]]:
    """Read a whole pose CSV (:func:`iter_pose_chunks`) -> ``((N, 6) poses [m, rad; frame S],
    labels)``, each label naming the file and line. For a large file use the chunks (what
    ``washout-gym kinematics --poses`` does)."""
    poses, labels = [], []
    for chunk, lines in iter_pose_chunks(path):
        poses.append(chunk)
        labels += [f"{show(path)}: line {int(n)}" for n in lines]
    return np.concatenate(poses), labels


def check_in_stroke(hexapod: Hexapod, poses: np.ndarray, labels: Sequence[str]) -> None:
    """An :class:`InputError` naming the first pose (by label) with a leg outside the
    stroke."""
    legs = hexapod.leg_lengths(poses)
    ok = hexapod.in_stroke(legs)
    if not ok.all():
        margins = hexapod.margins(legs)
        b = int(np.argmin(ok))
        out = np.flatnonzero(margins[b] < 0.0)
        raise InputError(
            f"{labels[b]}: pose {poses[b].tolist()} puts leg(s) {[int(i) + 1 for i in out]} "
            f"at {[round(float(legs[b, i]), 6) for i in out]} m, outside the stroke "
            f"[{hexapod.leg_min:.6g}, {hexapod.leg_max:.6g}] m")


def kinematics_report(hexapod: Hexapod, poses: np.ndarray, labels: Sequence[str]
                      ) -> list[dict[str, Any]]:
    """Leg lengths, margins and predicted limits of each pose, as JSON-ready objects.

    Raises :class:`InputError` naming the first pose (by label) with a leg outside the stroke.
    """
    check_in_stroke(hexapod, poses, labels)
    legs = hexapod.leg_lengths(poses)
    margins = hexapod.margins(legs)
    limits = {m: hexapod.predict_limits(poses, m) for m in METHODS}
    report = []
    for b in range(len(poses)):
        lim = {m: {ax: [float(limits[m][0][b, k]), float(limits[m][1][b, k])]
                   for k, ax in enumerate(("x", "y", "z"))} for m in METHODS}
        report.append({"legs_m": [float(v) for v in legs[b]],
                       "margins_m": [float(v) for v in margins[b]],
                       "limits": lim})
    return report


def table_title(hexapod: Hexapod) -> str:
    """The first line of :func:`format_table`."""
    return (f"stroke [{hexapod.leg_min:.4f}, {hexapod.leg_max:.4f}] m; limits are S-frame "
            f"coordinates [m] (z up) at which the axis stops, Table 2 included")


def format_table(poses: np.ndarray, report: list[dict[str, Any]], hexapod: Hexapod,
                 first: int = 1, title: bool = True) -> str:
    """The :func:`kinematics_report` of ``poses`` as text: per pose its leg lengths and
    margins [m] and the exact and seed predicted limits of x, y, z [m, S frame, z up];
    poses numbered from ``first``, the stroke line first with ``title``."""
    lines = [table_title(hexapod)] if title else []
    for b, (pose, r) in enumerate(zip(poses, report), start=first):
        if lines:
            lines.append("")
        lines.append(f"pose {b}: x={pose[0]:+.4f} y={pose[1]:+.4f} z={pose[2]:+.4f} m   "
                     f"phi={pose[3]:+.4f} theta={pose[4]:+.4f} psi={pose[5]:+.4f} rad")
        lines.append("  leg        " + "".join(f"{i:>9d}" for i in range(1, 7)))
        lines.append("  length [m] " + "".join(f"{v:9.4f}" for v in r["legs_m"]))
        lines.append("  margin [m] " + "".join(f"{v:9.4f}" for v in r["margins_m"]))
        lines.append("  axis   exact neg  exact pos   seed neg   seed pos")
        for ax in ("x", "y", "z"):
            e, s = r["limits"]["exact"][ax], r["limits"]["seed"][ax]
            lines.append(f"  {ax:<5}{e[0]:+11.4f}{e[1]:+11.4f}{s[0]:+11.4f}{s[1]:+11.4f}")
    return "\n".join(lines)
