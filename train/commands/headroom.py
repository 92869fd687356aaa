r"""``washout-gym headroom``: per family, the share of the tuned-to-oracle headroom each agent of
an evaluation captured (:mod:`washout_gym.train.evaluation.headroom`).

    washout-gym evaluate --agents reference tuned:T.json oracle:O.json policy:P.json \\
        --split heldout --output results/x
    washout-gym headroom results/x            # -> results/x/headroom.md, headroom.csv
"""

from __future__ import annotations

import argparse

from washout_gym.train.evaluation.headroom import write_headroom


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: the evaluation folder and where to write."""
    parser.add_argument("results", help="an evaluation's output folder (families.csv, "
                                        "summary.csv), with the tuned and oracle anchors")
    parser.add_argument("--output", default=None,
                        help="folder for headroom.md / headroom.csv (default: RESULTS)")


def run(args: argparse.Namespace) -> int:
    """Write the headroom table and print it."""
    path = write_headroom(args.results, args.output)
    print(path.read_text(encoding="utf-8"))
    return 0
