"""``washout-gym identity``: the washout's identity check, unlimited cab and pass-through
parameters (the computation: :mod:`washout_gym.train.diagnostics.identity`)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: limit-prediction schemes (exact, seed), scenarios, scenario config,
    JSON output."""
    parser.add_argument("--scheme", nargs="+", default=["exact", "seed"],
                        choices=["exact", "seed"], help="translational scheme(s) to check")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="scenarios of the library (default: a fixed set of synthetic "
                             "and JSBSim ones)")
    parser.add_argument("--scenario-config", default="pkg:scenarios.yaml",
                        help="scenario library config")
    parser.add_argument("--json", action="store_true", help="print JSON lines")


def run(args: argparse.Namespace) -> int:
    """Run the identity check for each scheme and print a table or (``--json``) one JSON object per
    result. Exit status 0."""
    from washout_gym.train.diagnostics.identity import (
        DEFAULT_SCENARIOS,
        format_table,
        identity_check,
    )

    names = args.scenarios or list(DEFAULT_SCENARIOS)
    results = [r for s in args.scheme for r in identity_check(s, names, args.scenario_config)]
    if args.json:
        for r in results:
            print(json.dumps(asdict(r)))
    else:
        print(format_table(results))
    return 0
