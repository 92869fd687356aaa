"""``washout-gym seed-check``: what the seed report's numbers imply, computed (the computation:
:mod:`washout_gym.train.diagnostics.seed_check`)."""

from __future__ import annotations

import argparse
import json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: sample count, seed, SPMS and FSAA configs, JSON output."""
    parser.add_argument("--samples", type=int, default=10000,
                        help="random in-stroke poses for the seed-vs-exact comparison")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random poses")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--config", default="pkg:spms.yaml", help="SPMS config (YAML)")
    parser.add_argument("--fsaa-config", default="pkg:fsaa.yaml", help="FSAA config (YAML)")



def run(args: argparse.Namespace) -> int:
    """Compute the seed-report checks and print them as text or (``--json``) JSON. Exit status 0."""
    from washout_gym.train.diagnostics.seed_check import compute, format_text

    r = compute(args.samples, args.seed, args.config, args.fsaa_config)
    if args.json:
        print(json.dumps(r))
    else:
        print(format_text(r))
    return 0
