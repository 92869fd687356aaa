"""The ``options`` of ``reset``, parsed in one place for the single env, the native vector env
and the SB3 adapter; and their seed check (:func:`check_seed`).

``options`` is None or a mapping whose only key is ``"scenario"``: a scenario name, or (vector
envs) a list of one name per member, None entries meaning "drawn as usual". Anything else is a
:class:`~washout_gym.envs.util.errors.ScenarioError` that names what was given and what is allowed.
Whether a name exists is checked by the episode runner, which knows the library.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import error
from gymnasium.utils import seeding

from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.text import quote

RESET_OPTIONS: tuple[str, ...] = ("scenario",)
"""Keys ``reset(options=...)`` accepts."""


def check_seed(seed: Any) -> None:
    """Refuse a seed that is not None or a non-negative int with Gymnasium's own seed error
    (:class:`gymnasium.error.Error`, from :func:`gymnasium.utils.seeding.np_random`), a bool
    too: an int to Python and to Gymnasium's check, but not a seed (``True`` seeded 1). The
    single env's and the native vector env's ``reset(seed=...)`` and the SB3 adapter's
    ``seed`` all check here, so they refuse the same seeds with the same message."""
    if isinstance(seed, bool):
        raise error.Error(f"Seed must be a python integer, not a bool, actual type: "
                          f"{type(seed)}")
    if seed is not None:
        seeding.np_random(seed)


def _mapping(options: Any) -> dict[str, Any]:
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ScenarioError(f"reset options must be a mapping such as {{'scenario': NAME}} or "
                            f"None, got {type(options).__name__} {quote(options)}")
    unknown = [k for k in options if k not in RESET_OPTIONS]
    if unknown:
        raise ScenarioError(f"unknown reset option(s) {quote(sorted(map(str, unknown)))}; "
                            f"allowed: {list(RESET_OPTIONS)}")
    return dict(options)


def _name(value: Any, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{what} must be a scenario name (a non-empty string), got "
                            f"{type(value).__name__} {quote(value)}")
    return value


def scenario_option(options: Any) -> str | None:
    """The scenario a single env's ``reset(options=...)`` asks for (None: draw one)."""
    value = _mapping(options).get("scenario")
    return None if value is None else _name(value, "reset option 'scenario'")


def scenario_options(options: Any, n: int) -> list[str | None] | None:
    """Per-member scenarios of a vector env's ``reset(options=...)`` for ``n`` members: one
    name for all, a sequence of ``n`` names (None entries: draw), or None (draw all)."""
    value = _mapping(options).get("scenario")
    if value is None:
        return None
    if isinstance(value, str):
        return [_name(value, "reset option 'scenario'")] * n
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, (bytes, bytearray)):
        raise ScenarioError(f"reset option 'scenario' must be a scenario name or a list of "
                            f"{n} names, got {type(value).__name__} {quote(value)}")
    if len(value) != n:
        raise ScenarioError(f"reset option 'scenario' as a list needs {n} names (one per "
                            f"member), got {len(value)}")
    return [None if v is None else _name(v, f"reset option 'scenario'[{i}]")
            for i, v in enumerate(value)]
