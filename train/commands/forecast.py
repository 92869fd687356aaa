"""``washout-gym fit-forecast``: fit the learned cue forecast of the causal MPC on the training
split and choose its settings on validation (the computation:
:mod:`washout_gym.train.tuning.forecast`; docs/physics.md §9.8).

    washout-gym fit-forecast --output runs/forecast   # forecaster.json, mpc.yaml, adaptive.yaml
                                                     # (--overwrite: replace an earlier fit)
    washout-gym evaluate --agents reference mpc_learned=mpc:runs/forecast/mpc.yaml \
        --split validation
"""

from __future__ import annotations

import argparse

from washout_gym.train.tuning.forecast import ForecastFitConfig, fit_forecast


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: the fit config and the output folder."""
    parser.add_argument("--config", default="pkg:tune/forecast.yaml",
                        help="the fit's settings (YAML; default %(default)s)")
    parser.add_argument("--output", required=True,
                        help="folder to write forecaster.json, mpc.yaml, adaptive.yaml and "
                             "fit.csv into")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the fit the output folder already holds (without it, "
                             "a folder holding one is refused; a folder holding another "
                             "command's output is refused always)")
    parser.add_argument("--seed", type=int, default=0,
                        help="0 (default): fit on the training split as it is; S >= 1: on a "
                             "bootstrap resample of its scenarios within each family")
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    """Fit, choose, write; print the chosen candidate. Exit status 0."""
    from washout_gym.envs.util.errors import InputError
    from washout_gym.envs.util.io import folder_in_use

    cfg = ForecastFitConfig.read(args.config)
    # one fit at a time per output folder (its four files come from one fit)
    with folder_in_use(args.output, "forecast output folder", InputError):
        res = fit_forecast(cfg, args.output, progress=None if args.no_progress else print,
                           seed=args.seed, overwrite=args.overwrite)
    fc = res.forecaster
    print(f"forecaster: {res.folder / 'forecaster.json'} ({fc.lags} lags every {fc.lag_steps} "
          f"sim steps, ridge {fc.fit['ridge']:g}); validation error "
          f"{fc.fit['validation_error']:.4f} against holding the present sample's "
          f"{res.hold_validation_error:.4f}; {res.seconds:.1f} s")
    print(f"fly it: washout-gym evaluate --agents reference "
          f"mpc_learned=mpc:{res.folder / 'mpc.yaml'} "
          f"mpc_adaptive=mpc:{res.folder / 'adaptive.yaml'} --split validation")
    return 0
