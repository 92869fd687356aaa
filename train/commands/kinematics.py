"""``washout-gym kinematics``: leg lengths, margins and predicted limits of SPMS poses (the
pose reading and the report: :mod:`washout_gym.train.diagnostics.kinematics_report`).

Poses are (x, y, z [m, simulator frame S: x fwd, y right, z UP], phi, theta, psi [rad]), on the
command line (``--pose``) or as a CSV file (``--poses``, header exactly ``x,y,z,phi,theta,psi``).
``--json`` prints one JSON list, one object per pose. A pose beyond the motion base's reach or
outside the stroke, a malformed CSV row or a non-finite number is an error (exit 2); the file is
read once, and nothing is printed unless every pose in it is good.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections.abc import Iterator

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: the SPMS config and the poses (``--pose`` or a ``--poses`` CSV file),
    JSON output."""
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--pose", nargs=6, metavar=("X", "Y", "Z", "PHI", "THETA", "PSI"),
                     help="one pose: x y z [m, frame S, z up] phi theta psi [rad]")
    src.add_argument("--poses", metavar="FILE.csv",
                     help="CSV of poses with the header exactly 'x,y,z,phi,theta,psi' "
                          "(m and rad, frame S)")
    parser.add_argument("--json", action="store_true", help="print one JSON list")
    parser.add_argument("--config", default="pkg:spms.yaml",
                        help="SPMS config (YAML); default the shipped spms.yaml")


def run(args: argparse.Namespace) -> int:
    """Print the leg lengths, margins and predicted limits of the poses as a table or (``--json``)
    one JSON list. Exit status 0."""
    from washout_gym.envs.config import load_spms
    from washout_gym.envs.physics.hexapod import Hexapod
    from washout_gym.train.diagnostics.kinematics_report import (
        SPOOL_BYTES,
        check_in_stroke,
        check_pose_file,
        format_table,
        kinematics_report,
        parse_pose_args,
        replay_pose_chunks,
    )

    spms = load_spms(args.config)
    hexapod = Hexapod.from_config(spms)
    # every pose is read (once) and checked before anything is printed (an error prints
    # nothing); the checked poses wait in a spool (a temporary file past SPOOL_BYTES) and are
    # reported from it chunk by chunk: memory does not grow with the file
    with tempfile.SpooledTemporaryFile(max_size=SPOOL_BYTES) as spool:
        chunks: Iterator[tuple[np.ndarray, list[str]]]
        if args.pose is not None:
            poses, labels = parse_pose_args(args.pose)
            check_in_stroke(hexapod, poses, labels)
            chunks = iter([(poses, labels)])
        else:
            sizes = check_pose_file(hexapod, args.poses, spool)
            chunks = replay_pose_chunks(args.poses, spool, sizes)
        first = 1
        if args.json:
            sys.stdout.write("[")
        for c, labels in chunks:
            report = kinematics_report(hexapod, c, labels)
            if args.json:
                sys.stdout.write(("" if first == 1 else ", ")
                                 + ", ".join(json.dumps(r) for r in report))
            else:
                print(format_table(c, report, hexapod, first=first, title=first == 1))
            first += len(c)
    if args.json:
        sys.stdout.write("]\n")
    return 0
