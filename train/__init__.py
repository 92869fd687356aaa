"""washout_gym.train: the workflows on top of the environments, in layers.

Each sub-package says in its docstring what lives there; a module may import its own
sub-package and the layers before it, never one after (tests/test_architecture.py checks
this and that there are no import circles):

1. ``common``: the headline score, a run's validated setup, optional-package checks;
2. ``scenarios``: scenario files, reports, JSBSim flights;
3. ``tuning``: static tuning and its Pareto front, the oracle, the closed-loop policy search;
4. ``evaluation``: splits, the evaluation, limit use, plots, the report, headroom;
5. ``learning``: SB3 training, the context agent's fit, the CleanRL-style PPO;
6. ``diagnostics``: benchmarks, stage profile, soak, seed check, identity, kinematics;
7. ``experiment``: the end-to-end pipeline;
8. ``commands``: the ``washout-gym`` console script, one module per subcommand.
"""
