"""The ``washout-gym`` command: one console script with subcommands.

Each subcommand lives in its own module of :mod:`washout_gym.train` exposing
``add_arguments(parser)`` and ``run(args) -> int``; modules are imported only when their
subcommand runs, so a light command (``kinematics``) does not pay for torch.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence

from washout_gym.envs.util.errors import WashoutGymError

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "kinematics": ("washout_gym.train.commands.kinematics",
                   "leg lengths, margins and predicted limits of SPMS poses"),
    "seed-check": ("washout_gym.train.commands.seed_check",
                   "what the seed report's numbers imply, computed"),
    "identity": ("washout_gym.train.commands.identity",
                 "the washout's identity check: unlimited cab, pass-through parameters"),
    "benchmark": ("washout_gym.train.commands.benchmark",
                  "throughput of the physics core / environments against CartPole"),
    "scenarios": ("washout_gym.train.commands.scenarios",
                  "aircraft-motion scenarios: list, show, import, export, build"),
    "tune": ("washout_gym.train.commands.tune",
             "CMA-ES static tuning of the washout on the training scenarios"),
    "fit-context": ("washout_gym.train.commands.context",
                    "fit a context agent: which bank vector suits the flight so far"),
    "fit-forecast": ("washout_gym.train.commands.forecast",
                     "fit the causal MPC's learned cue forecast (training split, validation)"),
    "train": ("washout_gym.train.commands.train",
              "train a PPO / SAC / TD3 / RecurrentPPO agent from a validated YAML config"),
    "evaluate": ("washout_gym.train.commands.evaluate",
                 "run agents on the same held-out scenarios and seeds; write a report"),
    "headroom": ("washout_gym.train.commands.headroom",
                 "per family: the share of the tuned-to-oracle headroom each agent captured"),
    "experiment": ("washout_gym.train.commands.experiment",
                   "tune + train (several seeds) + evaluate, end to end"),
    "soak": ("washout_gym.train.commands.soak",
             "long run with random actions: stroke violations, non-finite values, memory"),
}


_DIGITS = r"\d(?:_?\d)*"
NEGATIVE_NUMBER = re.compile(
    rf"^-(?:(?:{_DIGITS}(?:\.(?:{_DIGITS})?)?|\.{_DIGITS})(?:e[-+]?{_DIGITS})?"
    rf"|inf(?:inity)?|nan)$", re.IGNORECASE)
"""An argument that is a negative number in any form ``float()`` reads (``-1e200``, ``-.5``,
``-1_000``, ``-inf``, ``-nan``): each command's parser takes it for an option's value, not for
an option. argparse's own matcher knows only digits with at most a point (``-1``, ``-0.5``,
``-.5``), neither the exponent nor inf / nan, so ``--pose 0 -1e200 0 0 0 0`` failed with
"expected 6 arguments" instead of reaching the pose checks."""


def command_parser(name: str) -> argparse.ArgumentParser:
    """The parser of the subcommand ``name`` (its options added by its module's
    ``add_arguments``), which reads every :data:`NEGATIVE_NUMBER` as a value."""
    module = importlib.import_module(SUBCOMMANDS[name][0])
    sp = argparse.ArgumentParser(prog=f"washout-gym {name}", description=SUBCOMMANDS[name][1])
    sp._negative_number_matcher = NEGATIVE_NUMBER  # argparse's (private) matcher, set anew
    module.add_arguments(sp)
    return sp


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser: one subcommand per entry of :data:`SUBCOMMANDS` (each
    command's own options are added only when it is chosen, by :func:`command_parser`)."""
    parser = argparse.ArgumentParser(
        prog="washout-gym",
        description="Motion-washout tuning on the FSAA / emulated SPMS (NASA-Ames 1977).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        # arguments are added lazily (command_parser) for the chosen subcommand only
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``washout-gym`` command in ``argv`` (default ``sys.argv[1:]``); its exit status:
    the command's, 2 for a missing or unknown command or a washout-gym error (printed as one
    line on stderr), 130 when interrupted."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in SUBCOMMANDS:
        parser.parse_args(argv)  # prints help / the error listing the allowed commands
        return 2
    name = argv[0]
    args = command_parser(name).parse_args(argv[1:])
    module = importlib.import_module(SUBCOMMANDS[name][0])
    try:
        return int(module.run(args) or 0)
    except WashoutGymError as exc:
        print(f"washout-gym {name}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"washout-gym {name}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
