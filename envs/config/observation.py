"""The observation's blocks an env config may choose, by name, as data.

An env config's ``observation.blocks`` lists some of :data:`BLOCK_NAMES` (default: all, in this
order). Each name is a signal of the env's compiled step;
:data:`washout_gym.envs.observation.BLOCKS` gives each its meaning, unit and scale, in the same
order (tests/test_architecture.py checks the two agree). This module is configuration: it
imports nothing of the env.
"""

from __future__ import annotations

__all__ = ["BLOCK_NAMES"]

BLOCK_NAMES: tuple[str, ...] = (
    "aircraft_f", "aircraft_omega", "perceived_ac", "pose", "velocity", "margins", "limits",
    "action", "error_rms", "cue_features",
)
"""The blocks of the observation, in order: what ``observation.blocks`` may list."""
