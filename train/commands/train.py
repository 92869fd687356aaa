"""``washout-gym train``: train a PPO / SAC / TD3 / RecurrentPPO agent from a validated YAML
config."""

from __future__ import annotations

import argparse

from washout_gym.train.learning.training import check_resume_folder, read_train_config, train


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: train config, output folder, reference washout, timesteps, seed,
    resume."""
    parser.add_argument("--config", default="pkg:train/ppo.yaml",
                        help="train config (a path, a shipped name under configs/, or a run "
                             "folder's config.yaml; default %(default)s)")
    run_folder = parser.add_mutually_exclusive_group()  # continue the run, or replace it
    run_folder.add_argument("--resume", action="store_true",
                            help="continue the run in the config's output folder from "
                                 "last.zip (the step count continues)")
    parser.add_argument("--output", default=None, help="run folder (overrides the config)")
    run_folder.add_argument("--overwrite", action="store_true",
                            help="replace the run the folder already holds (without it, a new "
                                 "run into a folder with checkpoints is refused; either way the "
                                 "config is validated before anything is removed; not with "
                                 "--resume)")
    parser.add_argument("--total-timesteps", type=int, default=None,
                        help="total env steps (overrides the config). PPO / RecurrentPPO "
                             "update only on whole rollouts (n_steps x n_envs env steps, "
                             "4,096 in train/ppo.yaml): a total below one rollout is refused, "
                             "and one between whole rollouts is rounded up to the next (said "
                             "before training; progress counts to it). SAC / TD3: more than "
                             "learning_starts (before it no update is made), rounded up to "
                             "whole vector steps (train_freq x n_envs)")
    parser.add_argument("--seed", type=int, default=None, help="seed (overrides the config)")
    parser.add_argument("--reference", default=None, metavar="PATH",
                        help="the tuned set a = 0 stands for (sets env.overrides.reference): "
                             "a washout.yaml, or a tuner's best.json / output folder (its "
                             "washout.yaml); relative to the working directory")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--trust-checkpoint", action="store_true",
                        help="--resume from an older run's pickled statistics / replay buffer "
                             "(a pickle runs code from the file: only for files you trust)")


def run(args: argparse.Namespace) -> int:
    """Train (or resume) the run and print its folder, steps and best validation return; exit status
    0, or 130 when interrupted (checkpoint saved)."""
    from washout_gym.train.common.prerequisites import require_checkpoint, tuned_washout_file

    reference = None if args.reference is None else str(tuned_washout_file(args.reference))
    cfg = read_train_config(args.config, output=args.output, reference=reference,
                            total_timesteps=args.total_timesteps, seed=args.seed)
    if args.resume and args.output is None:
        check_resume_folder(cfg)   # a copied run's config.yaml names the original's folder
    if args.resume:
        require_checkpoint(cfg.output, f"washout-gym train --config {args.config}"
                           + (f" --output {args.output}" if args.output else ""))
    res = train(cfg, resume=args.resume, progress=not args.no_progress,
                trust_checkpoint=args.trust_checkpoint, overwrite=args.overwrite)
    from washout_gym.envs.util.text import show

    print(f"run folder: {show(res.run_dir)}")
    print(f"  steps: {res.num_timesteps} ({res.steps_per_second:.0f} steps/s this session, "
          f"{res.seconds:.0f} s)")
    what = "mean episode return" if cfg.evaluation.score == "return" else \
        "score (minus the headline's log-ratio against the env's reference drive)"
    print(f"  best validation {what}: {res.best_score:.6g} at step "
          f"{res.best_step}; checkpoints: {show(res.run_dir / 'best.zip')}, "
          f"{show(res.run_dir / 'last.zip')}")
    if res.interrupted:
        print(f"interrupted: checkpoint saved to {show(res.run_dir / 'last.zip')}; continue "
              f"with `washout-gym train --config {show(res.run_dir / 'config.yaml')} "
              f"--output {show(res.run_dir)} --resume`")
        return 130
    return 0
