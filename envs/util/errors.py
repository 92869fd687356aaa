"""Error types of washout-gym. Every error the library raises on bad input is one of these.

Their messages quote what users give (file names, header lines, scenario names): every message
passes through :func:`~washout_gym.envs.util.text.safe_message` when the error is made, so an ANSI
escape sequence in a file name is shown escaped, never obeyed by a terminal, and a 1 MB name
gives a message of a few thousand characters, however the message was built.
"""

from typing import Any

from washout_gym.envs.util.text import safe_message


class WashoutGymError(Exception):
    """Base class of every error washout-gym raises on bad input (message made safe to print:
    module docstring)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*(safe_message(a) if isinstance(a, str) else a for a in args))


class ConfigError(WashoutGymError, ValueError):
    """A configuration file or override is malformed: names the file, the key, the value and
    what is allowed."""


class UnknownOverrideError(ConfigError, TypeError):
    """An environment constructor got a keyword that is not an env config key. Also a
    ``TypeError`` with Python's "unexpected keyword argument" wording, as for any function,
    so that libraries probing optional constructor keywords (TorchRL's ``GymEnv`` tries
    ``frameskip``) recognise the refusal and go on without it."""


class ScenarioError(WashoutGymError, ValueError):
    """A scenario name, recording or cache entry is unknown or invalid."""


class ActionError(WashoutGymError, ValueError):
    """An action given to an environment is malformed (NaN, inf, wrong shape or dtype)."""


class CheckpointError(WashoutGymError, ValueError):
    """A checkpoint or agent file is missing or unreadable."""


class InputError(WashoutGymError, ValueError):
    """A command-line value or a user data file (e.g. a CSV of poses) is malformed or out of
    range: names the file, the row and the value."""
