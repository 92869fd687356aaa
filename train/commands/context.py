"""``washout-gym fit-context``: fit a context agent, which reads the flight's context from the
cue features and chooses a bank vector every step (the computation:
:mod:`washout_gym.train.learning.context`).

    washout-gym tune --bank channel-band --output runs/tune/bank     # the bank, if not shipped
    washout-gym fit-context --bank pkg:washout/bank_channel_band.json --output runs/context.json
    washout-gym evaluate --agents reference context:runs/context.json --split heldout
"""

from __future__ import annotations

import argparse

from washout_gym.agents.context import CHOICES
from washout_gym.train.learning.context import ContextFitConfig, fit_context


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: the bank, env config, network and fit settings, output file."""
    parser.add_argument("--bank", default="pkg:washout/bank_channel_band.json",
                        help="bank of tuned vectors (a bank.json of `washout-gym tune --bank`; "
                             "default: the shipped %(default)s)")
    parser.add_argument("--env-config", default="pkg:env/spms.yaml",
                        help="the env the agent acts in (default %(default)s)")
    parser.add_argument("--output", required=True, help="the agent file to write (JSON)")
    parser.add_argument("--hidden", type=int, nargs="+", default=[64, 64],
                        help="hidden layer widths (default 64 64)")
    parser.add_argument("--steps", type=int, default=3000, help="Adam steps (default 3000)")
    parser.add_argument("--learning-rate", type=float, default=3e-3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--choice", choices=list(CHOICES), default="argmax",
                        help="the most likely vector, or the probability-weighted blend")
    parser.add_argument("--warmup-s", type=float, default=3.0,
                        help="seconds on the bank's 'all' vector before choosing (default 3)")
    parser.add_argument("--hold-s", type=float, default=5.0,
                        help="least seconds between two switches (default 5)")
    parser.add_argument("--margin", type=float, default=0.2,
                        help="probability margin a new vector needs to take over (default 0.2)")
    parser.add_argument("--limit-weight", type=float, default=0.0, metavar="W",
                        help="add W x each vector's limit use (the reward's limit-hit term, "
                             "envs/limits.py) to its cost [log-ratio per unit of limit use; "
                             "default 0: the log-ratio alone]")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Fit a context agent and write it to ``--output``; print its train / validation cost and flown
    validation headline. Exit status 0."""
    cfg = ContextFitConfig(bank=args.bank, env=args.env_config, hidden=tuple(args.hidden),
                           steps=args.steps, learning_rate=args.learning_rate, seed=args.seed,
                           choice=args.choice, warmup_s=args.warmup_s, hold_s=args.hold_s,
                           margin=args.margin, limit_weight=args.limit_weight)
    res = fit_context(cfg, args.output, progress=not args.no_progress)
    print(f"context agent: {res.path}")
    print(f"  expected cost (mean log-ratio of the chosen vector, static, family-weighted): "
          f"train {res.train_loss:+.4f}, validation {res.validation_loss:+.4f} (best at step "
          f"{res.best_step})")
    print(f"  validation headline, flown: {100 * res.validation_headline:+.1f} % vs the "
          f"reference drive; {res.seconds:.1f} s")
    return 0
