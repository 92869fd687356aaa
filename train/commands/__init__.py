"""washout_gym.train.commands: the ``washout-gym`` console script, one module per subcommand.

``cli`` dispatches; each subcommand module exposes ``add_arguments(parser)`` and
``run(args) -> int`` and holds only argument parsing, printing and the call into the
library layers (common, scenarios, tuning, evaluation, learning, diagnostics, experiment).
Nothing imports the commands.
"""
