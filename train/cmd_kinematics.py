"""``washout-gym kinematics``: leg lengths, margins and predicted limits of SPMS poses (the
pose reading and the report: :mod:`washout_gym.train.kinematics_report`).

Poses are (x, y, z [m, simulator frame S: x fwd, y right, z UP], phi, theta, psi [rad]), on the
command line (``--pose``) or as a CSV file (``--poses``, header exactly ``x,y,z,phi,theta,psi``).
``--json`` prints one JSON list, one object per pose. A pose outside the stroke, a malformed CSV
row or a non-finite number is an error (exit 2).
"""

from __future__ import annotations

import argparse
import json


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
    from washout_gym.train.kinematics_report import (
        format_table,
        kinematics_report,
        parse_pose_args,
        read_poses_csv,
    )

    spms = load_spms(args.config)
    hexapod = Hexapod.from_config(spms)
    if args.pose is not None:
        poses, labels = parse_pose_args(args.pose)
    else:
        poses, labels = read_poses_csv(args.poses)
    report = kinematics_report(hexapod, poses, labels)
    if args.json:
        print(json.dumps(report))
    else:
        print(format_table(poses, report, hexapod))
    return 0
