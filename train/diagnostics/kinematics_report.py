"""Leg lengths, margins and predicted limits of SPMS poses (``washout-gym kinematics``).

Poses are (x, y, z [m, simulator frame S: x fwd, y right, z UP], phi, theta, psi [rad]), from
the command line (:func:`parse_pose_args`) or a CSV file (:func:`read_poses_csv`, header exactly
``x,y,z,phi,theta,psi``). For each pose :func:`kinematics_report` gives the six leg lengths [m]
(seed eq. 9), their margins to the stroke [m], and the translational position limits predicted
by the exact and the seed method (seed Appendix A; Table 2 included) [m, S frame], one
JSON-ready object per pose (what ``--json`` prints)::

    {"legs_m": [6], "margins_m": [6],
     "limits": {"exact": {"x": [neg, pos], "y": [...], "z": [...]}, "seed": {...}}}

A pose beyond the motion base's reach (:func:`reach`) or outside the stroke, a malformed CSV row
or a non-finite number is an :class:`InputError`. A pose file is read once, one line at a time,
checked in chunks of :data:`CHUNK_POSES` poses (:func:`check_pose_file`; the checked poses wait
in a temporary file, in memory up to :data:`SPOOL_BYTES`) and reported from there
(:func:`replay_pose_chunks`), so memory stays flat whatever the file's size.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from washout_gym.envs.physics.hexapod import METHODS, Hexapod
from washout_gym.envs.util.errors import InputError
from washout_gym.envs.util.reading import iter_lines, parse_float
from washout_gym.envs.util.text import number, quote, show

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
        labels += pose_labels(path, lines)
    return np.concatenate(poses), labels


def reach(hexapod: Hexapod) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)``, each ``(3,)`` [m, S frame]: the box of x, y, z outside which no pose
    puts every leg in its stroke, whatever its angles. The platform centroid lies at R = (x,
    y, -(z + z*)) from the base centroid and R = l_i - T A_i + B_i for each leg, so |R| <=
    L_max + |A_i| + |B_i| (the attach points' distances from their centroids) for every i."""
    r = hexapod.leg_max + float(np.min(np.linalg.norm(hexapod.upper, axis=1)
                                       + np.linalg.norm(hexapod.lower, axis=1)))
    z0 = hexapod.neutral_height
    return np.array([-r, -r, -r - z0]), np.array([r, r, r - z0])


SPOOL_BYTES = 8 * 2**20
"""Checked poses held in memory before they spill to a temporary file
(:func:`check_pose_file`): 56 bytes a pose (six coordinates and the line number), so about
150,000 poses."""


def check_pose_file(hexapod: Hexapod, path: str | Path, spool: IO[bytes],
                    chunk: int = CHUNK_POSES) -> list[int]:
    """Read the pose CSV ``path`` once (:func:`iter_pose_chunks`), check every pose
    (:func:`check_in_stroke`: the first bad one, in file order, is the :class:`InputError`) and
    write the poses and their line numbers to ``spool`` (a binary file, e.g. a
    ``SpooledTemporaryFile``), so that nothing need be printed before the whole file is known
    good and the file is not read again. Returns the sizes of the chunks written, for
    :func:`replay_pose_chunks`."""
    sizes: list[int] = []
    for poses, lines in iter_pose_chunks(path, chunk):
        check_in_stroke(hexapod, poses, pose_labels(path, lines))
        spool.write(np.ascontiguousarray(poses, dtype="<f8").tobytes())
        spool.write(np.ascontiguousarray(lines, dtype="<i8").tobytes())
        sizes.append(len(poses))
    return sizes


def replay_pose_chunks(path: str | Path, spool: IO[bytes], sizes: Sequence[int]
                       ) -> Iterator[tuple[np.ndarray, list[str]]]:
    """The chunks :func:`check_pose_file` wrote to ``spool`` (``sizes``), from its start: ``((n,
    6) poses [m, rad; frame S], labels)``, each label naming the file ``path`` and the line."""
    spool.seek(0)
    for n in sizes:
        poses = np.frombuffer(spool.read(48 * n), dtype="<f8").reshape(n, 6)
        lines = np.frombuffer(spool.read(8 * n), dtype="<i8")
        yield poses.astype(np.float64), pose_labels(path, lines)


def pose_labels(path: str | Path, lines: np.ndarray) -> list[str]:
    """``'<file>: line <n>'`` for each line number of a pose file."""
    shown = show(path)
    return [f"{shown}: line {int(n)}" for n in lines]


def check_reach(hexapod: Hexapod, poses: np.ndarray, labels: Sequence[str]) -> None:
    """An :class:`InputError` naming the first pose (by label) whose x, y or z lies beyond
    :func:`reach` (checked before any leg is computed: a pose of 1e308 m is refused so, not
    overflowed into an infinite leg). Angles are periodic: any finite one is a pose."""
    low, high = reach(hexapod)
    out = (poses[:, :3] < low) | (poses[:, :3] > high)
    if out.any():
        b = int(np.argmax(out.any(axis=1)))
        k = int(np.argmax(out[b]))
        raise InputError(
            f"{labels[b]}: pose {poses[b].tolist()}: {HEADER[k]} = {number(poses[b, k])} m is "
            f"beyond the reach of the motion base (no pose so far out puts every leg in the "
            f"stroke [{hexapod.leg_min:.6g}, {hexapod.leg_max:.6g}] m); allowed: x and y in "
            f"[{low[0]:.6g}, {high[0]:.6g}] m, z in [{low[2]:.6g}, {high[2]:.6g}] m (frame S, "
            f"z up)")


def check_in_stroke(hexapod: Hexapod, poses: np.ndarray, labels: Sequence[str]) -> None:
    """An :class:`InputError` naming the first pose (by label) beyond the motion base's
    reach (:func:`check_reach`) or with a leg outside the stroke."""
    check_reach(hexapod, poses, labels)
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
